#include "extract/image_decoders.h"

// clang-format off
#include <cstdio>  // jpeglib.h needs FILE declared first
#include <jpeglib.h>
// clang-format on
#include <png.h>

#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/check.h"

namespace onral::extract {
namespace {

// OpenCV's limits on an image it reads (CV_IO_MAX_IMAGE_WIDTH, CV_IO_MAX_IMAGE_PIXELS).
constexpr std::uint64_t kMaxSide = 1 << 20;
constexpr std::uint64_t kMaxPixels = 1 << 30;
// Deflate turns one byte into at most 1032 (a 258-byte match coded in 2 bits).
constexpr std::uint64_t kMaxDeflateRatio = 1032;

std::string SizeText(std::uint64_t width, std::uint64_t height) {
  return std::to_string(width) + "x" + std::to_string(height) + " pixels";
}

// The reason OpenCV would refuse an image of this size, or "" if it would not.
std::string TooLarge(std::uint64_t width, std::uint64_t height) {
  if (width <= kMaxSide && height <= kMaxSide && width * height <= kMaxPixels) return "";
  return SizeText(width, height) + ", more than an image may have";
}

// One PNG decode's input and error text. Plain data: libpng leaves its functions by longjmp.
struct PngState {
  const unsigned char* data = nullptr;
  std::size_t size = 0, offset = 0;
  char message[256] = {};
};

void PngRead(png_structp png, png_bytep out, png_size_t length) {
  auto* state = static_cast<PngState*>(png_get_io_ptr(png));
  if (length > state->size - state->offset) png_error(png, "the file ends early (truncated)");
  std::memcpy(out, state->data + state->offset, length);
  state->offset += length;
}

void PngError(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof state->message, "%s", message);
  png_longjmp(png, 1);
}

// Warnings (an incorrect sRGB profile, a bad CRC of an ancillary chunk) change no pixel read.
void PngWarning(png_structp, png_const_charp) {}

struct PngHeader {
  png_uint_32 width = 0, height = 0;
  std::size_t file_row_bytes = 0;  // as stored
  std::size_t row_bytes = 0;       // as decoded (RGB)
};

// Reads the header and asks for OpenCV's IMREAD_COLOR transformations, but RGB rather than
// BGR. False (the reason in the state) on a libpng error.
bool ReadPngHeader(png_structp png, png_infop info, PngHeader* header) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  int bit_depth = 0, color_type = 0;
  png_get_IHDR(png, info, &header->width, &header->height, &bit_depth, &color_type, nullptr,
               nullptr, nullptr);
  header->file_row_bytes = png_get_rowbytes(png, info);
  if (bit_depth == 16) png_set_strip_16(png);
  png_set_strip_alpha(png);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) == 0) {
    if (bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
    png_set_gray_to_rgb(png);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  header->row_bytes = png_get_rowbytes(png, info);
  return true;
}

// The image rows and what follows them up to IEND (as OpenCV, which reads to the end).
bool ReadPngRows(png_structp png, png_infop end_info, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, end_info);
  return true;
}

// A size OpenCV would refuse, or more pixel bytes than the file's compressed data can hold.
void CheckPngSize(const PngHeader& header, std::size_t file_size) {
  const std::uint64_t width = header.width, height = header.height;
  if (const std::string reason = TooLarge(width, height); !reason.empty())
    throw std::runtime_error(reason);
  if (height * header.file_row_bytes > kMaxDeflateRatio * file_size) {
    throw std::runtime_error(SizeText(width, height) + " cannot come from " +
                             std::to_string(file_size) + " bytes (truncated or damaged)");
  }
}

// libjpeg's error manager with a place to jump to and the first message.
struct JpegErrors {
  jpeg_error_mgr manager;  // first: libjpeg's err pointer is this struct's address
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {};
  bool warned = false;
};

void JpegError(j_common_ptr info) {
  auto* errors = reinterpret_cast<JpegErrors*>(info->err);
  info->err->format_message(info, errors->message);
  std::longjmp(errors->jump, 1);
}

// Level -1 is a warning: corrupt data libjpeg decodes around (gray fill after a truncation).
// Levels >= 0 are trace messages.
void JpegMessage(j_common_ptr info, int level) {
  auto* errors = reinterpret_cast<JpegErrors*>(info->err);
  if (level >= 0 || errors->warned) return;
  info->err->format_message(info, errors->message);
  errors->warned = true;
}

void JpegOutput(j_common_ptr) {}

// Every entropy-coded byte is read, but at 1/8 scale with the fast IDCT: a fraction of a full
// decode. False (the message in `errors`) on a libjpeg error.
bool DecodeJpegQuietly(jpeg_decompress_struct* info, JpegErrors* errors, std::string_view bytes) {
  if (setjmp(errors->jump)) return false;
  jpeg_create_decompress(info);
  info->mem->max_memory_to_use = 512L << 20;  // a progressive file's coefficients
  jpeg_mem_src(info, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(info, TRUE);
  const std::uint64_t width = info->image_width, height = info->image_height;
  if (const std::string reason = TooLarge(width, height); !reason.empty()) {
    std::snprintf(errors->message, sizeof errors->message, "%s", reason.c_str());
    return false;
  }
  info->scale_num = 1;
  info->scale_denom = 8;
  info->dct_method = JDCT_IFAST;
  info->do_fancy_upsampling = FALSE;
  jpeg_start_decompress(info);
  JSAMPARRAY row = (*info->mem->alloc_sarray)(reinterpret_cast<j_common_ptr>(info), JPOOL_IMAGE,
                                              info->output_width * info->output_components, 1);
  while (info->output_scanline < info->output_height) jpeg_read_scanlines(info, row, 1);
  jpeg_finish_decompress(info);
  return true;
}

// Little-endian fields of a BMP header; the caller has checked that they are in the file.
std::uint32_t Le32(std::string_view bytes, std::size_t at) {
  std::uint32_t value = 0;
  for (int k = 3; k >= 0; --k) value = value << 8 | static_cast<unsigned char>(bytes[at + k]);
  return value;
}
std::uint32_t Le16(std::string_view bytes, std::size_t at) {
  return static_cast<unsigned char>(bytes[at]) | static_cast<unsigned char>(bytes[at + 1]) << 8;
}

// Walks RLE8 (bits 8) or RLE4 (bits 4) codes from `at` to the end-of-bitmap code.
void CheckRleStream(std::string_view bytes, std::size_t at, int bits) {
  const auto need = [&](std::size_t count) {
    if (count > bytes.size() - at)
      throw std::runtime_error("the run-length data ends early (truncated)");
  };
  while (true) {
    need(2);
    const unsigned count = static_cast<unsigned char>(bytes[at]);
    const unsigned code = static_cast<unsigned char>(bytes[at + 1]);
    at += 2;
    if (count > 0 || code == 0) continue;  // a run, or the end of a line
    if (code == 1) return;                 // the end of the bitmap
    if (code == 2) {                       // a move by (dx, dy)
      need(2);
      at += 2;
      continue;
    }
    const std::size_t data = bits == 8 ? code : (code + 1) / 2;  // `code` literal pixels
    need(data + data % 2);
    at += data + data % 2;
  }
}

}  // namespace

void CheckBmp(std::string_view bytes) {
  const std::size_t size = bytes.size();
  if (size < 18 || 14 + static_cast<std::uint64_t>(Le32(bytes, 14)) > size)
    throw std::runtime_error("the file ends inside the BMP header (truncated)");
  const std::uint64_t header = Le32(bytes, 14), offset = Le32(bytes, 10);
  std::uint64_t width = 0, height = 0, bits = 0, compression = 0, colors = 0;
  if (header == 12) {  // OS/2 BITMAPCOREHEADER
    width = Le16(bytes, 18);
    height = Le16(bytes, 20);
    bits = Le16(bytes, 24);
  } else if (header >= 36 && header <= INT32_MAX) {  // BITMAPINFOHEADER and its successors
    width = Le32(bytes, 18);
    const auto signed_height = static_cast<std::int32_t>(Le32(bytes, 22));  // < 0: top down
    height = signed_height < 0 ? -static_cast<std::int64_t>(signed_height) : signed_height;
    bits = Le16(bytes, 28);
    compression = Le32(bytes, 30);
    colors = Le32(bytes, 46);
  } else {
    throw std::runtime_error("BMP header of " + std::to_string(header) + " bytes");
  }
  if (const std::string reason = TooLarge(width, height); !reason.empty())
    throw std::runtime_error(reason);
  if (compression > 3)  // none, RLE8, RLE4, bit fields
    throw std::runtime_error("BMP compression " + std::to_string(compression) + " (not 0-3)");
  if (bits <= 8) {
    if (colors > 256)
      throw std::runtime_error("BMP palette of " + std::to_string(colors) +
                               " colours (at most 256)");
    const std::uint64_t entries = colors == 0 || header == 12 ? 1ull << bits : colors;
    if (14 + header + entries * (header == 12 ? 3 : 4) > size)
      throw std::runtime_error("the file ends inside the BMP palette (truncated)");
  }
  if (bits == 16 && compression == 3 && 14 + header + 12 > size)
    throw std::runtime_error("the file ends inside the BMP colour masks (truncated)");
  if (compression == 1 || compression == 2) {
    if (offset > size) throw std::runtime_error("the file ends before the pixels (truncated)");
    CheckRleStream(bytes, offset, compression == 1 ? 8 : 4);
    return;
  }
  const std::uint64_t end = offset + (width * bits + 31) / 32 * 4 * height;
  if (end > size) {
    throw std::runtime_error(SizeText(width, height) + " need " + std::to_string(end) +
                             " bytes, the file has " + std::to_string(size) + " (truncated)");
  }
}

bool IsBmp(std::string_view bytes) { return bytes.size() >= 2 && bytes.substr(0, 2) == "BM"; }

bool IsPng(std::string_view bytes) {
  return bytes.size() >= 8 &&
         png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0;
}

bool IsJpeg(std::string_view bytes) {
  return bytes.size() >= 2 && bytes.substr(0, 2) == "\xFF\xD8";
}

Image DecodePng(std::string_view bytes) {
  PngState state;
  state.data = reinterpret_cast<const unsigned char*>(bytes.data());
  state.size = bytes.size();
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, PngError, PngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  png_infop end_info = png ? png_create_info_struct(png) : nullptr;
  struct Destroy {
    png_structp* png;
    png_infop *info, *end_info;
    ~Destroy() {
      if (*png != nullptr) png_destroy_read_struct(png, info, end_info);
    }
  } destroy{&png, &info, &end_info};
  if (info == nullptr || end_info == nullptr) throw std::runtime_error("libpng: out of memory");
  png_set_read_fn(png, &state, PngRead);
  PngHeader header;
  if (!ReadPngHeader(png, info, &header)) throw std::runtime_error(state.message);
  CheckPngSize(header, bytes.size());
  ONRAL_CHECK(header.row_bytes == static_cast<std::size_t>(header.width) * 3);
  Image image(static_cast<int>(header.width), static_cast<int>(header.height), 3);
  std::vector<png_bytep> rows(header.height);
  for (png_uint_32 y = 0; y < header.height; ++y)
    rows[y] = image.pixels.data() + static_cast<std::size_t>(y) * header.row_bytes;
  if (!ReadPngRows(png, end_info, rows.data())) throw std::runtime_error(state.message);
  return image;
}

void CheckJpeg(std::string_view bytes) {
  JpegErrors errors;
  jpeg_decompress_struct info{};
  info.err = jpeg_std_error(&errors.manager);
  errors.manager.error_exit = JpegError;
  errors.manager.emit_message = JpegMessage;
  errors.manager.output_message = JpegOutput;
  const bool decoded = DecodeJpegQuietly(&info, &errors, bytes);
  jpeg_destroy_decompress(&info);
  if (!decoded || errors.warned) throw std::runtime_error(errors.message);
}

}  // namespace onral::extract
