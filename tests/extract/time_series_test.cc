#include "extract/time_series.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/atomic_file.h"
#include "tests/testing/scratch.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path path = onral::testing::ScratchRoot() / "extract_series" / name;
  WriteFileAtomically(path, text);
  return path;
}

std::string ErrorOf(const fs::path& path, int channels = 0) {
  try {
    ReadTimeSeries(path, channels);
  } catch (const std::exception& error) {
    return error.what();
  }
  return "";
}

TEST(TimeSeriesTest, ConstantEffortGivesConstantBins) {
  std::string text = "t,j1,j2,j3,j4,j5,j6,j7\n";
  for (int i = 0; i < 50; ++i) {
    text += std::to_string(i * 0.02);
    for (int j = 1; j <= 7; ++j) text += "," + std::to_string(j * 1.5);
    text += "\n";
  }
  const auto bins = TemporalBins(ReadTimeSeries(Write("constant.csv", text), 7), 10);
  ASSERT_EQ(bins.size(), 70u);
  for (int j = 0; j < 7; ++j) {
    for (int b = 0; b < 10; ++b) EXPECT_DOUBLE_EQ(bins[j * 10 + b], (j + 1) * 1.5) << j << "," << b;
  }
}

TEST(TimeSeriesTest, RampGivesBinMeans) {
  std::string text = "t,e\n";
  for (int i = 0; i <= 1000; ++i)
    text += std::to_string(i / 1000.0) + "," + std::to_string(i / 1000.0) + "\n";
  const auto bins = TemporalBins(ReadTimeSeries(Write("ramp.csv", text)), 10);
  for (int b = 0; b < 10; ++b) EXPECT_NEAR(bins[b], (b + 0.5) / 10, 2e-3) << b;
}

TEST(TimeSeriesTest, SparseSamplesAreInterpolated) {
  // Samples at t = 0 and t = 1 only: empty bins take the line between them.
  const auto bins = TemporalBins(ReadTimeSeries(Write("sparse.csv", "t,e\n0,0\n1,10\n")), 4);
  EXPECT_DOUBLE_EQ(bins[0], 0.0);
  EXPECT_DOUBLE_EQ(bins[1], 3.75);
  EXPECT_DOUBLE_EQ(bins[2], 6.25);
  EXPECT_DOUBLE_EQ(bins[3], 10.0);
}

TEST(TimeSeriesTest, SpanBeyondDoubleRangeStillBins) {
  // t_last - t_first overflows to infinity: each bin still gets its sample or the line between.
  const auto bins =
      TemporalBins(ReadTimeSeries(Write("huge_span.csv", "t,e\n-1e308,1\n1e308,3\n")), 10);
  ASSERT_EQ(bins.size(), 10u);
  EXPECT_DOUBLE_EQ(bins[0], 1.0);
  EXPECT_DOUBLE_EQ(bins[9], 3.0);
  for (int b = 1; b < 9; ++b) EXPECT_NEAR(bins[b], 1.0 + 2.0 * (b + 0.5) / 10, 1e-12) << b;
}

TEST(TimeSeriesTest, FingerSummaryFinalOrFull) {
  const auto series =
      ReadTimeSeries(Write("fingers.csv", "t,f1,f2\n0,1.0,0.9\n0.5,0.2,0.5\n1,0.3,0.4\n"));
  EXPECT_EQ(FingerSummary(series), (std::vector<double>{0.3, 0.4}));
  EXPECT_EQ(FingerSummary(series, FingerSummaryKind::kFull),
            (std::vector<double>{1.0, 0.3, 0.2, 0.9, 0.4, 0.4}));
}

TEST(TimeSeriesTest, BadInputNamesFileLineAndField) {
  EXPECT_EQ(ErrorOf(Write("cols.csv", "t,a,b\n0,1,2\n1,2\n")),
            Write("cols.csv", "t,a,b\n0,1,2\n1,2\n").string() + ":3: expected 3 columns, got 2");
  EXPECT_NE(ErrorOf(Write("nan.csv", "t,a\n0,nan\n"))
                .find("nan.csv:2: field a (column 2): value is not finite"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("joints.csv", "t,a,b\n0,1,2\n"), 7)
                .find("joints.csv:1: expected 7 channels after t, header has 2"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("time.csv", "t,a\n0,1\n0,2\n"))
                .find("time.csv:3: field t (column 1): time does not increase"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("empty.csv", "t,a\n")).find("no samples"), std::string::npos);
}

}  // namespace
}  // namespace onral::extract
