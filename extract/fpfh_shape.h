#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace onral::extract {

/// Options of FpfhShape(): PCL normals and Fast Point Feature Histograms (Rusu et al. 2009).
struct FpfhShapeOptions {
  int normal_neighbors = 10;   // k nearest points for each normal (unit-free, unlike a radius)
  int feature_neighbors = 20;  // k nearest points for each FPFH
  int max_points = 2000;       // larger clouds are subsampled (seeded) first; 0 = all
  std::uint64_t seed = 1;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// 33 values: the mean FPFH over the cloud's points, each of its three 11-bin
/// sub-histograms (f[0..10] angle theta, f[11..21] alpha, f[22..32] phi, PCL's order) scaled
/// to sum 1. @throws std::runtime_error with fewer than feature_neighbors + 1 finite points.
std::vector<double> FpfhShape(const std::vector<std::array<float, 3>>& points,
                              const FpfhShapeOptions& options = {});

/// Reads the x, y, z of a PCD file (DATA ascii, binary or binary_compressed), dropping
/// non-finite points. The header is checked against itself and its point count against
/// the data before anything is allocated, so a broken or hostile file costs no more memory
/// than its own size.
/// @throws std::runtime_error naming the file (and line) if it is not a PCD file of x y z
/// floats, its data disagree with its header, or it has no finite point.
std::vector<std::array<float, 3>> ReadPointCloud(const std::filesystem::path& path);

/// The encodings of a PCD file's DATA section.
enum class PcdData { kAscii, kBinary, kBinaryCompressed };
/// Writes a PCD file through PCL's writer; for tests and fixtures.
void WritePointCloud(const std::filesystem::path& path,
                     const std::vector<std::array<float, 3>>& points,
                     PcdData data = PcdData::kAscii);

}  // namespace onral::extract
