#include "extract/fpfh_shape.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "common/atomic_file.h"
#include "tests/testing/scratch.h"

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
                        static_cast<float>(0.1 * std::sin(th) * std::sin(ph)),
                        static_cast<float>(0.1 * std::cos(th))});
    }
  }
  return points;
}

// On a plane all normals are parallel and perpendicular to every displacement, so each of
// the three FPFH angles is 0: the middle bin (5 of 11) of each sub-histogram.
TEST(FpfhShapeTest, PlaneFillsTheMiddleBins) {
  const auto h = FpfhShape(Plane());
  ASSERT_EQ(h.size(), 33u);
  for (int part = 0; part < 3; ++part)
    EXPECT_GT(h[part * 11 + 5], 0.95) << "sub-histogram " << part;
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

fs::path PcdDir() {
  const fs::path dir = onral::testing::ScratchRoot() / "extract_fpfh";
  fs::create_directories(dir);
  return dir;
}

// The error ReadPointCloud() gives for a file holding `content`, or "" when it reads.
std::string PcdError(const std::string& name, const std::string& content) {
  const fs::path file = PcdDir() / name;
  WriteFileAtomically(file, content);
  try {
    ReadPointCloud(file);
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "";
}

TEST(FpfhShapeTest, PcdRoundTripAndBrokenFile) {
  const fs::path dir = PcdDir();
  WritePointCloud(dir / "plane.pcd", Plane());
  EXPECT_EQ(ReadPointCloud(dir / "plane.pcd").size(), 900u);
  EXPECT_EQ(
      PcdError("broken.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\nDATA ascii\n1 2\n"),
      (dir / "broken.pcd").string() + ":4: SIZE has 2 entries, FIELDS has 3");
  EXPECT_THROW(FpfhShape({{0, 0, 0}, {1, 0, 0}}), std::runtime_error);
}

TEST(FpfhShapeTest, PclsThreeEncodingsReadTheSamePoints) {
  std::vector<std::array<float, 3>> points = Sphere();
  points[5] = {std::nanf(""), 0.f, 0.f};  // dropped, as from PCL's reader
  std::vector<std::array<float, 3>> finite = points;
  finite.erase(finite.begin() + 5);
  const fs::path dir = PcdDir();
  for (PcdData data : {PcdData::kBinary, PcdData::kBinaryCompressed}) {
    WritePointCloud(dir / "encoded.pcd", points, data);
    EXPECT_EQ(ReadPointCloud(dir / "encoded.pcd"), finite) << static_cast<int>(data);
  }
  // ASCII is written with 8 significant digits: the same points within float rounding.
  WritePointCloud(dir / "encoded.pcd", points, PcdData::kAscii);
  const auto ascii = ReadPointCloud(dir / "encoded.pcd");
  ASSERT_EQ(ascii.size(), finite.size());
  for (std::size_t i = 0; i < ascii.size(); ++i) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ascii[i][k], finite[i][k], 1e-7);
  }
}

std::string AsciiCloud(const std::string& points_line, int rows) {
  std::string text =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 500\nHEIGHT 1\n" +
      points_line + "\nDATA ascii\n";
  for (int i = 0; i < rows; ++i)
    text += std::to_string(i * 0.01) + " 0.5 " + std::to_string(i % 7) + "\n";
  return text;
}

TEST(FpfhShapeTest, NotAPcdFileIsAnErrorWithItsLine) {
  const std::string dir = PcdDir().string();
  EXPECT_EQ(PcdError("garbage.pcd", "garbage"),
            dir + "/garbage.pcd:1: not a PCD header line (unknown keyword 'garbage')");
  EXPECT_EQ(PcdError("nul.pcd", std::string(64, '\0')),
            dir + "/nul.pcd:1: not a PCD header (NUL byte)");
  EXPECT_EQ(PcdError("empty.pcd", ""), dir + "/empty.pcd: is empty, not a PCD file");
  std::string random(4096, '\0');
  std::uint32_t state = 12345;
  for (char& c : random) c = static_cast<char>((state = state * 1664525u + 1013904223u) >> 24);
  EXPECT_NE(PcdError("random.pcd", random), "");
  EXPECT_EQ(
      PcdError("xy.pcd", "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n1 2\n"),
      dir + "/xy.pcd:6: FIELDS has no z (no x y z point data)");
  fs::create_directories(PcdDir() / "folder.pcd");
  EXPECT_THROW(
      {
        try {
          ReadPointCloud(PcdDir() / "folder.pcd");
        } catch (const std::runtime_error& error) {
          EXPECT_EQ(std::string(error.what()), dir + "/folder.pcd: is a directory");
          throw;
        }
      },
      std::runtime_error);
}

TEST(FpfhShapeTest, PointCountIsCheckedAgainstTheData) {
  const std::string dir = PcdDir().string();
  ASSERT_EQ(PcdError("fine.pcd", AsciiCloud("POINTS 500", 500)), "");
  // A count the file cannot hold is refused before anything of that size is allocated.
  EXPECT_EQ(PcdError("huge.pcd", AsciiCloud("POINTS 999999999", 500)),
            dir + "/huge.pcd:8: POINTS 999999999 is not WIDTH x HEIGHT = 500");
  std::string huge_width = AsciiCloud("POINTS 999999999", 500);
  huge_width.replace(huge_width.find("WIDTH 500"), 9, "WIDTH 999999999");
  EXPECT_EQ(PcdError("huge_width.pcd", huge_width),
            dir + "/huge_width.pcd:510: POINTS says 999999999, the file ends after 500");
  EXPECT_EQ(PcdError("overflow.pcd", AsciiCloud("POINTS 99999999999999999999", 500)),
            dir + "/overflow.pcd:8: POINTS is not a count below 2^32");
  EXPECT_EQ(PcdError("negative.pcd", AsciiCloud("POINTS -3", 500)),
            dir + "/negative.pcd:8: POINTS is not a count below 2^32");
  EXPECT_EQ(PcdError("short_row.pcd", AsciiCloud("POINTS 500", 499) + "1 2\n"),
            dir + "/short_row.pcd:509: expected 3 values, got 2");
  EXPECT_EQ(PcdError("word.pcd", AsciiCloud("POINTS 500", 499) + "1 2 abc\n"),
            dir + "/word.pcd:509: 'abc' is not a number");
  EXPECT_EQ(PcdError("extra.pcd", AsciiCloud("POINTS 500", 501)),
            dir + "/extra.pcd:510: more data than POINTS 500");

  std::string binary =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 999999999\nHEIGHT 1\n"
      "POINTS 999999999\nDATA binary\n" +
      std::string(500 * 12, '\0');
  EXPECT_EQ(PcdError("huge_binary.pcd", binary),
            dir +
                "/huge_binary.pcd:9: POINTS 999999999 of 12 bytes need 11999999988 bytes of data, "
                "the file has 6000");
  std::string compressed =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 500\nPOINTS 500\n"
      "DATA binary_compressed\n" +
      std::string("\xff\xff\xff\x7f\x70\x17\0\0", 8) + "abc";
  EXPECT_EQ(PcdError("huge_compressed.pcd", compressed),
            dir + "/huge_compressed.pcd:7: compressed size 2147483647 exceeds the 3 bytes of data");
  compressed.replace(compressed.size() - 11, 4, std::string("\x03\0\0\0", 4));
  EXPECT_EQ(PcdError("bad_lzf.pcd", compressed),
            dir + "/bad_lzf.pcd:7: binary_compressed data does not decompress to 6000 bytes");
}

}  // namespace
}  // namespace onral::extract
