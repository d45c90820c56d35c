#include "extract/surf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "test_images.h"

namespace onral::extract {
namespace {

const SurfKeypoint& Strongest(const SurfFeatures& f) { return f.keypoints.front(); }

// A disk of radius r: the strongest keypoint sits at its centre, and its box-filter side
// grows in proportion to r. With OpenCV's SURF geometry (lobe L/3, s = 1.2 L / 9) the
// measured optimum is s = r / 2, i.e. L = 3.75 r (the scale-normalised Gaussian optimum,
// r / sqrt(2), would be 1.41x that: Bay's "9x9 ~ sigma 1.2" understates the box's scale).
TEST(SurfTest, FindsBlobAtItsPositionAndScale) {
  for (double radius : {6.0, 12.0, 24.0}) {
    const Image image = testing::Disk(256, 256, 128.3, 120.6, radius);
    const SurfFeatures f = DetectAndDescribeSurf(image);
    ASSERT_FALSE(f.keypoints.empty()) << "radius " << radius;
    const SurfKeypoint& kp = Strongest(f);
    EXPECT_NEAR(kp.x, 128.3, 1.0) << "radius " << radius;
    EXPECT_NEAR(kp.y, 120.6, 1.0) << "radius " << radius;
    EXPECT_NEAR(kp.size / (3.75 * radius), 1.0, 0.1) << "radius " << radius << " size " << kp.size;
    EXPECT_EQ(kp.laplacian, -1);  // bright blob: negative trace
  }
}

TEST(SurfTest, DarkBlobHasPositiveLaplacian) {
  const Image image = testing::Disk(128, 128, 64, 64, 8, /*inside=*/10, /*outside=*/220);
  const SurfFeatures f = DetectAndDescribeSurf(image);
  ASSERT_FALSE(f.keypoints.empty());
  EXPECT_EQ(Strongest(f).laplacian, 1);
}

TEST(SurfTest, ConstantImageHasNoKeypoints) {
  EXPECT_TRUE(DetectAndDescribeSurf(Image(100, 80, 1, 128)).keypoints.empty());
  EXPECT_TRUE(
      DetectAndDescribeSurf(Image(5, 5, 1, 0)).keypoints.empty());  // smaller than any filter
}

TEST(SurfTest, DescriptorsAreUnitLengthAndSized) {
  const Image image = testing::Texture(320, 240, 7);
  for (bool extended : {false, true}) {
    SurfOptions options;
    options.extended = extended;
    const SurfFeatures f = DetectAndDescribeSurf(image, options);
    ASSERT_GT(f.keypoints.size(), 20u);
    EXPECT_EQ(f.descriptor_size, extended ? 128u : 64u);
    EXPECT_EQ(f.descriptors.size(), f.keypoints.size() * f.descriptor_size);
    for (std::size_t i = 0; i < f.keypoints.size(); ++i) {
      const auto d = f.descriptor(i);
      const double norm = std::sqrt(std::inner_product(d.begin(), d.end(), d.begin(), 0.0));
      EXPECT_NEAR(norm, 1.0, 1e-4) << "keypoint " << i;
    }
    for (std::size_t i = 1; i < f.keypoints.size(); ++i)
      EXPECT_GE(f.keypoints[i - 1].response, f.keypoints[i].response);
  }
}

TEST(SurfTest, HigherThresholdKeepsASubset) {
  const Image image = testing::Texture(320, 240, 3);
  SurfOptions low, high;
  high.hessian_threshold = 4 * low.hessian_threshold;
  const auto a = DetectAndDescribeSurf(image, low), b = DetectAndDescribeSurf(image, high);
  EXPECT_LT(b.keypoints.size(), a.keypoints.size());
  for (const auto& kp : b.keypoints) EXPECT_GT(kp.response, high.hessian_threshold);
  SurfOptions capped;
  capped.max_keypoints = 10;
  EXPECT_EQ(DetectAndDescribeSurf(image, capped).keypoints.size(), 10u);
}

// Rotating by 90 degrees moves (x, y) to (H - 1 - y, x); the descriptors must still match.
TEST(SurfTest, RotatedImageMatchesByRatioTest) {
  const Image image = testing::Texture(320, 240, 11);
  const Image rotated = Rotate90(image);
  const SurfFeatures a = DetectAndDescribeSurf(image), b = DetectAndDescribeSurf(rotated);
  ASSERT_GT(a.keypoints.size(), 30u);
  int accepted = 0, correct = 0, with_partner = 0;
  for (std::size_t i = 0; i < a.keypoints.size(); ++i) {
    const float ex = image.height - 1 - a.keypoints[i].y, ey = a.keypoints[i].x;
    bool partner = false;
    for (const auto& kp : b.keypoints) partner = partner || std::hypot(kp.x - ex, kp.y - ey) < 2.0;
    if (!partner) continue;  // detection differs (border, box rounding): not a descriptor question
    ++with_partner;
    double best = 1e9, second = 1e9;
    std::size_t best_j = 0;
    for (std::size_t j = 0; j < b.keypoints.size(); ++j) {
      double d = 0;
      for (std::size_t k = 0; k < a.descriptor_size; ++k)
        d += std::pow(a.descriptor(i)[k] - b.descriptor(j)[k], 2);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (std::sqrt(best) < 0.8 * std::sqrt(second)) {
      ++accepted;
      if (std::hypot(b.keypoints[best_j].x - ex, b.keypoints[best_j].y - ey) < 2.0) ++correct;
    }
  }
  ASSERT_GT(with_partner, 30);
  EXPECT_GT(accepted, 0.7 * with_partner) << accepted << " of " << with_partner;
  EXPECT_GT(correct, 0.95 * accepted) << correct << " of " << accepted;
}

TEST(SurfTest, UprightDiffersOnlyInOrientation) {
  const Image image = testing::Texture(320, 240, 5);
  SurfOptions upright;
  upright.upright = true;
  const SurfFeatures o = DetectAndDescribeSurf(image), u = DetectAndDescribeSurf(image, upright);
  ASSERT_EQ(o.keypoints.size(), u.keypoints.size());
  int rotated = 0;
  for (std::size_t i = 0; i < o.keypoints.size(); ++i) {
    EXPECT_EQ(o.keypoints[i].x, u.keypoints[i].x);
    EXPECT_EQ(o.keypoints[i].y, u.keypoints[i].y);
    EXPECT_EQ(o.keypoints[i].size, u.keypoints[i].size);
    EXPECT_EQ(o.keypoints[i].response, u.keypoints[i].response);
    EXPECT_EQ(u.keypoints[i].angle, 0.0f);
    rotated += std::abs(o.keypoints[i].angle) > 1.0f;
  }
  EXPECT_GT(rotated, static_cast<int>(o.keypoints.size()) / 2);
  EXPECT_NE(o.descriptors, u.descriptors);
}

// Orientation is equivariant: a 90-degree clockwise turn adds 90 degrees (y-down axes).
TEST(SurfTest, OrientationTurnsWithTheImage) {
  const Image image = testing::Texture(320, 240, 13);
  const SurfFeatures a = DetectAndDescribeSurf(image), b = DetectAndDescribeSurf(Rotate90(image));
  int pairs = 0, agree = 0;
  for (const auto& p : a.keypoints) {
    const float ex = image.height - 1 - p.y, ey = p.x;
    for (const auto& q : b.keypoints) {
      if (std::hypot(q.x - ex, q.y - ey) > 1.0 || std::abs(q.size - p.size) > 1.0) continue;
      ++pairs;
      const float d = std::fmod(q.angle - p.angle - 90.0f + 720.0f, 360.0f);
      agree += std::min(d, 360.0f - d) < 10.0f;
      break;
    }
  }
  ASSERT_GT(pairs, 30);
  EXPECT_GT(agree, 0.85 * pairs) << agree << " of " << pairs;
}

TEST(SurfTest, MaskKeepsKeypointsOnTheObject) {
  Image image = testing::Disk(200, 100, 50, 50, 8);
  const Image right = testing::Disk(200, 100, 150, 50, 8);
  for (int y = 0; y < 100; ++y) {
    for (int x = 100; x < 200; ++x) image.at(x, y) = right.at(x, y);
  }
  Image mask(200, 100, 1, 0);
  for (int y = 0; y < 100; ++y) {
    for (int x = 100; x < 200; ++x) mask.at(x, y) = 255;
  }
  const SurfFeatures all = DetectAndDescribeSurf(image),
                     masked = DetectAndDescribeSurf(image, {}, &mask);
  ASSERT_LT(masked.keypoints.size(), all.keypoints.size());
  ASSERT_FALSE(masked.keypoints.empty());
  for (const auto& kp : masked.keypoints) EXPECT_GE(kp.x, 99.5f);
  EXPECT_EQ(masked.descriptors.size(), masked.keypoints.size() * 128);
}

TEST(SurfTest, OptionsNameTheBrokenField) {
  SurfOptions options;
  options.num_octaves = 0;
  try {
    DetectAndDescribeSurf(Image(10, 10, 1), options);
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "SurfOptions::num_octaves must be in [1, 8]");
  }
}

}  // namespace
}  // namespace onral::extract
