#pragma once

#include <string_view>

#include "extract/image.h"

namespace onral::extract {

/// Decodes a PNG file's bytes to 8-bit RGB exactly as OpenCV's imread(IMREAD_COLOR) does
/// (16-bit samples cut to their high byte, alpha dropped, palette and gray expanded, gamma
/// ignored), with libpng's own messages caught rather than printed. @throws std::runtime_error
/// with the reason (libpng's message, a truncated file, a size the bytes cannot hold).
Image DecodePng(std::string_view bytes);

/// Decodes a JPEG file's bytes once without output, so that whatever libjpeg would print (an
/// error, or a warning such as "Premature end of JPEG file", after which it would fill the
/// rest of the image with gray) becomes an exception instead. @throws std::runtime_error with
/// libjpeg's message.
void CheckJpeg(std::string_view bytes);

/// Checks that a BMP file holds every byte its header describes (header, palette, pixel rows
/// or run-length codes): OpenCV's BMP reader throws on a short file, and OpenCV prints the
/// exception before it returns no image. @throws std::runtime_error with the reason.
void CheckBmp(std::string_view bytes);

/// True if `bytes` start with the PNG signature, a JPEG start-of-image marker, "BM".
bool IsPng(std::string_view bytes);
bool IsJpeg(std::string_view bytes);
bool IsBmp(std::string_view bytes);

}  // namespace onral::extract
