#include "extract/fpfh_shape.h"

#include <cmath>
#include <filesystem>
#include <numbers>

#include <gtest/gtest.h>

#include "common/atomic_file.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

std::vector<std::array<float, 3>> Plane() {
  std::vector<std::array<float, 3>> points;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) points.push_back({i * 0.01f, j * 0.01f + 0.003f * (i % 2), 0.5f});
  }
  return points;
}

std::vector<std::array<float, 3>> Sphere() {
  std::vector<std::array<float, 3>> points;
  for (int i = 1; i < 30; ++i) {
    for (int j = 0; j < 40; ++j) {
      const double th = std::numbers::pi * i / 30, ph = 2 * std::numbers::pi * j / 40;
      points.push_back({static_cast<float>(0.1 * std::sin(th) * std::cos(ph)),
                        static_cast<float>(0.1 * std::sin(th) * std::sin(ph)), static_cast<float>(0.1 * std::cos(th))});
    }
  }
  return points;
}

// On a plane all normals are parallel and perpendicular to every displacement, so each of
// the three FPFH angles is 0: the middle bin (5 of 11) of each sub-histogram.
TEST(FpfhShapeTest, PlaneFillsTheMiddleBins) {
  const auto h = FpfhShape(Plane());
  ASSERT_EQ(h.size(), 33u);
  for (int part = 0; part < 3; ++part) EXPECT_GT(h[part * 11 + 5], 0.95) << "sub-histogram " << part;
}

TEST(FpfhShapeTest, SphereDiffersFromPlane) {
  const auto plane = FpfhShape(Plane()), sphere = FpfhShape(Sphere());
  double sum = 0, distance = 0;
  for (int k = 0; k < 33; ++k) {
    sum += sphere[k];
    distance += std::abs(plane[k] - sphere[k]);
  }
  EXPECT_NEAR(sum, 3.0, 1e-9);
  EXPECT_GT(distance, 0.5);
}

TEST(FpfhShapeTest, PcdRoundTripAndBrokenFile) {
  const char* env = std::getenv("ONRAL_TEST_TMP");
  const fs::path dir = fs::path(env != nullptr ? env : "/tmp") / "extract_fpfh";
  fs::create_directories(dir);
  WritePointCloud(dir / "plane.pcd", Plane());
  EXPECT_EQ(ReadPointCloud(dir / "plane.pcd").size(), 900u);
  WriteFileAtomically(dir / "broken.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\nDATA ascii\n1 2\n");
  try {
    ReadPointCloud(dir / "broken.pcd");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("broken.pcd: cannot read PCD file"), std::string::npos) << error.what();
  }
  EXPECT_THROW(FpfhShape({{0, 0, 0}, {1, 0, 0}}), std::runtime_error);
}

}  // namespace
}  // namespace onral::extract
