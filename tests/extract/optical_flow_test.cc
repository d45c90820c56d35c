#include "extract/optical_flow.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "test_images.h"

namespace onral::extract {
namespace {

// Frames of a texture translated by (dx, dy) pixels per frame (cropped from a larger one).
std::vector<Image> Translating(int dx, int dy, int num_frames) {
  const Image big = testing::Texture(260, 220, 21, 1500, 4.0);
  std::vector<Image> frames;
  for (int f = 0; f < num_frames; ++f) {
    Image frame(160, 120, 3);
    for (int y = 0; y < 120; ++y) {
      for (int x = 0; x < 160; ++x) {
        for (int c = 0; c < 3; ++c) frame.at(x, y, c) = big.at(x + 50 - f * dx, y + 50 - f * dy, c);
      }
    }
    frames.push_back(frame);
  }
  return frames;
}

TEST(OpticalFlowTest, TranslationRightLandsInBinZero) {
  const auto summary = OpticalFlowSummary(Translating(3, 0, 4));
  ASSERT_EQ(summary.size(), 10u);
  EXPECT_GT(summary[0], 0.8);
  EXPECT_NEAR(summary[8], 3.0, 0.5);  // mean magnitude, px per frame
}

TEST(OpticalFlowTest, TranslationDownLandsInBinTwo) {
  const auto summary = OpticalFlowSummary(Translating(0, 2, 4));
  EXPECT_EQ(std::max_element(summary.begin(), summary.begin() + 8) - summary.begin(), 2);
  EXPECT_GT(summary[2], 0.8);
  EXPECT_NEAR(summary[8], 2.0, 0.4);
}

TEST(OpticalFlowTest, StillFramesHaveNoMotion) {
  const auto summary = OpticalFlowSummary(Translating(0, 0, 3));
  EXPECT_LT(summary[8], 0.05);
}

TEST(OpticalFlowTest, OneFrameIsAnError) {
  EXPECT_THROW(OpticalFlowSummary(Translating(1, 0, 1)), std::runtime_error);
}

}  // namespace
}  // namespace onral::extract
