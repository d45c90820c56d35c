#include "extract/color_histogram.h"

#include <gtest/gtest.h>

#include <numeric>

namespace onral::extract {
namespace {

Image Filled(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Image image(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      image.at(x, y, 0) = r;
      image.at(x, y, 1) = g;
      image.at(x, y, 2) = b;
    }
  }
  return image;
}

TEST(ColorHistogramTest, HalfRedHalfBlueIn4x4x4) {
  Image image = Filled(10, 10, 255, 0, 0);
  for (int y = 5; y < 10; ++y) {
    for (int x = 0; x < 10; ++x) {
      image.at(x, y, 0) = 0;
      image.at(x, y, 2) = 200;  // 200 * 4 / 256 = 3
    }
  }
  ColorHistogramOptions options;
  options.bins_per_channel = 4;
  const auto result = ColorHistogram({image}, nullptr, options);
  ASSERT_EQ(result.histogram.size(), 64u);
  EXPECT_DOUBLE_EQ(result.histogram[(3 * 4 + 0) * 4 + 0], 0.5);  // red
  EXPECT_DOUBLE_EQ(result.histogram[(0 * 4 + 0) * 4 + 3], 0.5);  // blue
  EXPECT_DOUBLE_EQ(std::accumulate(result.histogram.begin(), result.histogram.end(), 0.0), 1.0);
}

TEST(ColorHistogramTest, DefaultIs512BinsAndAveragesFrames) {
  const auto result = ColorHistogram(
      {Filled(4, 4, 0, 255, 0), Filled(4, 4, 0, 255, 0), Filled(4, 4, 255, 255, 255)}, nullptr);
  ASSERT_EQ(result.histogram.size(), 512u);
  EXPECT_NEAR(result.histogram[(0 * 8 + 7) * 8 + 0], 2.0 / 3, 1e-12);
  EXPECT_NEAR(result.histogram[511], 1.0 / 3, 1e-12);
}

TEST(ColorHistogramTest, BackgroundLeavesOnlyTheObject) {
  const Image background = Filled(20, 20, 90, 90, 90);
  Image frame = background;
  for (int y = 2; y < 12; ++y) {
    for (int x = 3; x < 13; ++x) {
      frame.at(x, y, 0) = 250;
      frame.at(x, y, 1) = 250;
      frame.at(x, y, 2) = 0;  // yellow
    }
  }
  const auto result = ColorHistogram({frame}, &background);
  EXPECT_TRUE(result.used_background);
  EXPECT_EQ(result.num_pixels, 100);
  EXPECT_DOUBLE_EQ(result.histogram[(7 * 8 + 7) * 8 + 0], 1.0);
  // Nothing differs from the background: falls back to all pixels.
  const auto empty = ColorHistogram({background}, &background);
  EXPECT_FALSE(empty.used_background);
  EXPECT_DOUBLE_EQ(empty.histogram[(2 * 8 + 2) * 8 + 2], 1.0);
}

TEST(ColorHistogramTest, BackgroundOfAnotherSizeIsAnError) {
  const Image background = Filled(4, 4, 0, 0, 0);
  EXPECT_THROW(ColorHistogram({Filled(5, 4, 0, 0, 0)}, &background), std::runtime_error);
}

}  // namespace
}  // namespace onral::extract

namespace onral::extract {
namespace {

TEST(ForegroundMaskTest, MedianIsTheEmptySceneAndOpeningDropsThinEdges) {
  // Three frames of a gray scene, each with a red square somewhere else: the median is gray.
  std::vector<Image> frames;
  for (int k = 0; k < 3; ++k) {
    Image frame = Filled(30, 30, 100, 100, 100);
    for (int y = 2; y < 10; ++y) {
      for (int x = 2 + 9 * k; x < 10 + 9 * k; ++x) frame.at(x, y, 0) = 250;
    }
    frames.push_back(frame);
  }
  const Image background = MedianImage(frames);
  EXPECT_EQ(background.pixels, Filled(30, 30, 100, 100, 100).pixels);

  Image frame = frames[0];
  for (int y = 0; y < 30; ++y) frame.at(25, y, 1) = 0;  // a 1-pixel line (e.g. an arm's edge)
  const Image mask = ForegroundMask(frame, background, 40);
  int on = 0;
  for (auto v : mask.pixels) on += v != 0;
  EXPECT_EQ(on, 64);  // the 8x8 square survives the opening, the line does not
  EXPECT_EQ(mask.at(25, 20), 0);
  EXPECT_EQ(ForegroundMask(frame, background, 40, 0).at(25, 20), 255);
}

}  // namespace
}  // namespace onral::extract
