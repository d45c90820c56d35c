// ReadImage's own PNG decoding and JPEG check against OpenCV's imread, and broken files: one
// exception naming the file, nothing printed by libpng or libjpeg.
#include "extract/image_decoders.h"

#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "extract/image.h"
#include "tests/testing/scratch.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

struct PngSpec {
  std::string name;
  int bit_depth = 8;
  int color_type = PNG_COLOR_TYPE_RGB;
  bool interlaced = false;
  bool transparency = false;  // a tRNS chunk
  bool gamma = false;         // a gAMA chunk (OpenCV ignores it)
};

void AppendToString(png_structp png, png_bytep data, png_size_t length) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<char*>(data), length);
}

// A 13x7 PNG of seeded random samples, written by libpng: palettes, 1-4 bit gray, tRNS and
// interlacing are beyond what OpenCV writes.
std::string EncodeTestPng(const PngSpec& spec) {
  constexpr int kWidth = 13, kHeight = 7;
  std::string bytes;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_set_write_fn(png, &bytes, AppendToString, nullptr);
  png_set_IHDR(png, info, kWidth, kHeight, spec.bit_depth, spec.color_type,
               spec.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  std::mt19937 rng(static_cast<unsigned>(spec.bit_depth * 31 + spec.color_type));
  const int levels = 1 << spec.bit_depth;
  if (spec.color_type == PNG_COLOR_TYPE_PALETTE) {
    std::vector<png_color> palette(levels);
    for (auto& c : palette) c = {png_byte(rng()), png_byte(rng()), png_byte(rng())};
    png_set_PLTE(png, info, palette.data(), levels);
  }
  if (spec.transparency) {
    if (spec.color_type == PNG_COLOR_TYPE_PALETTE) {
      std::vector<png_byte> alpha(levels / 2 + 1, 100);
      png_set_tRNS(png, info, alpha.data(), static_cast<int>(alpha.size()), nullptr);
    } else {
      png_color_16 key{};
      key.gray = key.red = key.green = key.blue = 1;
      png_set_tRNS(png, info, nullptr, 0, &key);
    }
  }
  if (spec.gamma) png_set_gAMA(png, info, 0.5);
  png_write_info(png, info);
  const int channels = png_get_channels(png, info);
  const std::size_t row_bytes = (kWidth * channels * spec.bit_depth + 7) / 8;
  std::vector<std::vector<png_byte>> rows(kHeight, std::vector<png_byte>(row_bytes));
  for (auto& row : rows)
    for (auto& byte : row) byte = static_cast<png_byte>(rng());
  std::vector<png_bytep> pointers;
  for (auto& row : rows) pointers.push_back(row.data());
  png_write_image(png, pointers.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return bytes;
}

// What OpenCV's imread(IMREAD_COLOR) makes of a file, as RGB bytes (empty if it fails).
std::vector<std::uint8_t> OpenCvPixels(const fs::path& file) {
  const cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) return {};
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return std::vector<std::uint8_t>(rgb.data, rgb.data + rgb.total() * 3);
}

// The exception text of ReadImage(file) (empty if it read), with stderr captured: libpng and
// libjpeg must not print.
std::string ReadError(const fs::path& file, std::string* printed) {
  ::testing::internal::CaptureStderr();
  std::string error;
  try {
    ReadImage(file);
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  *printed = ::testing::internal::GetCapturedStderr();
  return error;
}

std::vector<PngSpec> PngSpecs() {
  std::vector<PngSpec> specs;
  for (bool interlaced : {false, true}) {
    const std::string suffix = interlaced ? "_interlaced" : "";
    for (int depth : {1, 2, 4, 8, 16})
      specs.push_back(
          {"gray" + std::to_string(depth) + suffix, depth, PNG_COLOR_TYPE_GRAY, interlaced});
    for (int depth : {1, 2, 4, 8}) {
      specs.push_back(
          {"palette" + std::to_string(depth) + suffix, depth, PNG_COLOR_TYPE_PALETTE, interlaced});
      specs.push_back({"palette_trns" + std::to_string(depth) + suffix, depth,
                       PNG_COLOR_TYPE_PALETTE, interlaced, true});
    }
    for (int depth : {8, 16}) {
      const std::string d = std::to_string(depth);
      specs.push_back({"gray_alpha" + d + suffix, depth, PNG_COLOR_TYPE_GRAY_ALPHA, interlaced});
      specs.push_back({"rgb" + d + suffix, depth, PNG_COLOR_TYPE_RGB, interlaced});
      specs.push_back({"rgba" + d + suffix, depth, PNG_COLOR_TYPE_RGB_ALPHA, interlaced});
      specs.push_back({"gray_trns" + d + suffix, depth, PNG_COLOR_TYPE_GRAY, interlaced, true});
      specs.push_back({"rgb_trns" + d + suffix, depth, PNG_COLOR_TYPE_RGB, interlaced, true});
    }
    specs.push_back({"rgb_gamma" + suffix, 8, PNG_COLOR_TYPE_RGB, interlaced, false, true});
  }
  return specs;
}

TEST(ImageDecodersTest, EveryKindOfPngReadsAsOpenCvReadsIt) {
  const fs::path dir = testing::ScratchDir("image_decoders_png");
  for (const PngSpec& spec : PngSpecs()) {
    const fs::path file = dir / (spec.name + ".png");
    WriteFileAtomically(file, EncodeTestPng(spec));
    const auto expected = OpenCvPixels(file);
    ASSERT_FALSE(expected.empty()) << spec.name;
    std::string printed;
    EXPECT_EQ(ReadError(file, &printed), "") << spec.name;
    EXPECT_EQ(printed, "") << spec.name;
    const Image image = ReadImage(file);
    EXPECT_EQ(image.width, 13) << spec.name;
    EXPECT_EQ(image.height, 7) << spec.name;
    EXPECT_EQ(image.channels, 3) << spec.name;
    EXPECT_EQ(image.pixels, expected) << spec.name;
  }
}

// Cut anywhere or with a damaged byte: refused exactly when OpenCV refuses it, and always
// with our message alone.
TEST(ImageDecodersTest, BrokenPngsFailAsInOpenCvButQuietly) {
  const fs::path dir = testing::ScratchDir("image_decoders_broken_png");
  const std::string good = EncodeTestPng({"rgb", 8, PNG_COLOR_TYPE_RGB});
  std::vector<std::string> broken;
  for (std::size_t size = 0; size < good.size(); size += 7) broken.push_back(good.substr(0, size));
  for (std::size_t at = 8; at < good.size(); at += 11) {
    std::string damaged = good;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x20);
    broken.push_back(damaged);
  }
  int refused = 0;
  for (std::size_t k = 0; k < broken.size(); ++k) {
    const fs::path file = dir / ("broken_" + std::to_string(k) + ".png");
    WriteFileAtomically(file, broken[k]);
    const bool opencv_reads = !OpenCvPixels(file).empty();
    std::string printed;
    const std::string error = ReadError(file, &printed);
    EXPECT_EQ(printed, "") << k;
    EXPECT_EQ(error.empty(), opencv_reads) << k << ": " << error;
    if (!error.empty()) {
      ++refused;
      EXPECT_EQ(error.rfind(file.string() + ": cannot read image", 0), 0u) << error;
    }
    if (opencv_reads && error.empty()) {
      EXPECT_EQ(ReadImage(file).pixels, OpenCvPixels(file));
    }
  }
  EXPECT_GT(refused, static_cast<int>(broken.size()) / 2);
  std::string printed;
  const fs::path cut = dir / "broken_10.png";
  EXPECT_EQ(ReadError(cut, &printed),
            cut.string() + ": cannot read image: the file ends early (truncated)");
}

// A PNG whose header claims more pixels than its few bytes can hold is refused before any
// pixel memory is allocated.
TEST(ImageDecodersTest, APngClaimingHugeSizeIsRefusedFromItsSize) {
  std::string bytes = EncodeTestPng({"gray8", 8, PNG_COLOR_TYPE_GRAY});
  // IHDR's width and height (big-endian, after the signature, length and type), then its CRC.
  const unsigned char huge[8] = {0, 0, 0x4e, 0x20, 0, 0, 0x4e, 0x20};  // 20000 x 20000
  bytes.replace(16, 8, reinterpret_cast<const char*>(huge), 8);
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(bytes.data() + 12), 17);
  for (int k = 0; k < 4; ++k) bytes[29 + k] = static_cast<char>((crc >> (24 - 8 * k)) & 0xff);
  try {
    DecodePng(bytes);
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()), "20000x20000 pixels cannot come from " +
                                             std::to_string(bytes.size()) +
                                             " bytes (truncated or damaged)");
  }
}

std::string EncodeTestJpeg() {
  cv::Mat image(48, 64, CV_8UC3);
  std::mt19937 rng(7);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 4, y * 5, static_cast<uchar>(rng() % 64));
  std::vector<uchar> bytes;
  cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, 90});
  return std::string(bytes.begin(), bytes.end());
}

// An EXIF segment (APP1) with one IFD entry: orientation 6 (rotate 90 degrees clockwise).
std::string WithExifOrientation(const std::string& jpeg) {
  const std::string tiff("II*\0\x08\0\0\0\x01\0\x12\x01\x03\0\x01\0\0\0\x06\0\0\0\0\0\0\0", 26);
  const std::string payload = std::string("Exif\0\0", 6) + tiff;
  const std::size_t length = payload.size() + 2;
  const std::string segment = std::string("\xFF\xE1", 2) + static_cast<char>(length >> 8) +
                              static_cast<char>(length & 0xff) + payload;
  return jpeg.substr(0, 2) + segment + jpeg.substr(2);
}

TEST(ImageDecodersTest, JpegsReadAsOpenCvReadsThemAndTruncatedOnesAreRefused) {
  const fs::path dir = testing::ScratchDir("image_decoders_jpeg");
  const std::string good = EncodeTestJpeg();
  for (const auto& [name, bytes] : {std::pair<std::string, std::string>{"plain", good},
                                    {"rotated", WithExifOrientation(good)}}) {
    const fs::path file = dir / (name + ".jpg");
    WriteFileAtomically(file, bytes);
    const Image image = ReadImage(file);
    EXPECT_EQ(image.pixels, OpenCvPixels(file)) << name;
    EXPECT_EQ(image.width, name == "plain" ? 64 : 48) << name;
  }
  // OpenCV returns a truncated JPEG with gray rows after a line on stderr; we refuse it.
  int refused = 0;
  for (std::size_t size = 0; size + 2 < good.size(); size += 97) {
    const fs::path file = dir / ("cut_" + std::to_string(size) + ".jpg");
    WriteFileAtomically(file, good.substr(0, size));
    std::string printed;
    const std::string error = ReadError(file, &printed);
    EXPECT_EQ(printed, "") << size;
    EXPECT_EQ(error.rfind(file.string() + ": cannot read image", 0), 0u) << size << ": " << error;
    refused += !error.empty();
  }
  EXPECT_GT(refused, 5);
  const fs::path cut = dir / "cut_970.jpg";
  std::string printed;
  EXPECT_EQ(ReadError(cut, &printed),
            cut.string() + ": cannot read image: Premature end of JPEG file");
}

// The ISPY32 photos (when the datasets are on this machine): no warning, OpenCV's pixels.
TEST(ImageDecodersTest, Ispy32PhotosReadAsBefore) {
  fs::path images;
  const char* data_dir = std::getenv("DATA_DIR");
  for (const fs::path& root : {fs::path(data_dir ? data_dir : ""),
                               fs::path(ONRAL_SOURCE_DIR) / ".." / "shared" / "datasets"}) {
    if (!root.empty() && fs::is_directory(root / "ispy32" / "images"))
      images = root / "ispy32" / "images";
  }
  if (images.empty()) GTEST_SKIP() << "ISPY32 photos not found (set DATA_DIR)";
  int photos = 0;
  for (const auto& entry : fs::directory_iterator(images)) {
    EXPECT_EQ(ReadImage(entry.path()).pixels, OpenCvPixels(entry.path())) << entry.path();
    ++photos;
  }
  EXPECT_EQ(photos, 32);
}

TEST(ImageDecodersTest, WriteImageIsAtomicAndNamesAnUnknownFormat) {
  const fs::path dir = testing::ScratchDir("image_decoders_write");
  Image image(5, 4, 3, 90);
  image.at(2, 1, 0) = 250;
  WriteImage(dir / "out.png", image);
  EXPECT_EQ(ReadImage(dir / "out.png").pixels, image.pixels);
  try {
    WriteImage(dir / "out.xyz", image);
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / "out.xyz").string() + ": cannot write image (no encoder for '.xyz')");
  }
  EXPECT_FALSE(fs::exists(dir / "out.xyz"));
}

}  // namespace
}  // namespace onral::extract
