// Image files (extract/image.h ReadImage): our PNG decoder and JPEG check, then OpenCV for
// JPEG and other formats; then the gray image SURF and flow start from.
#include <cstdint>
#include <exception>

#include "extract/image.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = onral::fuzz::WriteScratchFile("frame.png", onral::fuzz::AsText(data, size));
  try {
    onral::extract::ToGray(onral::extract::ReadImage(path));
  } catch (const std::exception&) {
  }
  return 0;
}
