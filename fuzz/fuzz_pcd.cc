// PCD point clouds, ascii, binary or binary_compressed (extract/fpfh_shape.h ReadPointCloud).
#include <cstdint>
#include <exception>

#include "extract/fpfh_shape.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = onral::fuzz::WriteScratchFile("cloud.pcd", onral::fuzz::AsText(data, size));
  try {
    onral::extract::ReadPointCloud(path);
  } catch (const std::exception&) {
  }
  return 0;
}
