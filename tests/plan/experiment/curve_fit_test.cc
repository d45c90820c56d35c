#include "plan/experiment/curve_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace onral::plan {
namespace {

TEST(FitSaturatingCurve, RecoversKnownParameters) {
  // acc(h) = 0.9 - (0.9 - 0.6) exp(-h / 0.8) on 11 points of [0, 3] h.
  std::vector<double> x, y;
  for (int i = 0; i <= 10; ++i) {
    x.push_back(0.3 * i);
    y.push_back(0.9 - 0.3 * std::exp(-x.back() / 0.8));
  }
  const SaturatingFit fit = FitSaturatingCurve(x, y);
  EXPECT_NEAR(fit.asymptote, 0.9, 1e-6);
  EXPECT_NEAR(fit.initial, 0.6, 1e-6);
  EXPECT_NEAR(fit.tau, 0.8, 1e-5);
  EXPECT_LT(fit.rms, 1e-7);
  EXPECT_TRUE(fit.converged);
  EXPECT_EQ(fit.num_points, 11);
  // 0.95 * 0.9 = 0.855: exp(-h / 0.8) = 0.045 / 0.3, h = 0.8 ln(0.3 / 0.045) = 1.51766...
  EXPECT_NEAR(fit.x_to_95, 0.8 * std::log(0.3 / 0.045), 1e-5);
  EXPECT_NEAR(SaturatingValue(fit, fit.x_to_95), 0.855, 1e-6);
}

TEST(FitSaturatingCurve, ResidualOfNoisyPoints) {
  // Alternating +-0.01 around a known curve: the fit's RMS is close to 0.01, not 0.
  std::vector<double> x, y;
  for (int i = 0; i <= 20; ++i) {
    x.push_back(0.25 * i);
    y.push_back(0.85 - 0.2 * std::exp(-x.back() / 1.5) + (i % 2 ? 0.01 : -0.01));
  }
  const SaturatingFit fit = FitSaturatingCurve(x, y);
  EXPECT_NEAR(fit.asymptote, 0.85, 0.01);
  EXPECT_NEAR(fit.rms, 0.01, 0.002);
}

TEST(FitSaturatingCurve, FlatOrDecreasingCurveReachesItsLevelAtOnce) {
  const std::vector<double> x{0, 1, 2, 3}, y{0.8, 0.79, 0.78, 0.78};
  const SaturatingFit fit = FitSaturatingCurve(x, y);
  EXPECT_EQ(fit.x_to_95, 0);
  EXPECT_NEAR(fit.asymptote, 0.78, 0.01);
}

TEST(FitSaturatingCurve, BoundedAsymptoteOfALinearCurve) {
  // A straight line 0.8 + 0.02 h never saturates: with the asymptote bounded by 1 it stays 1.
  std::vector<double> x, y;
  for (int i = 0; i <= 10; ++i) x.push_back(0.3 * i), y.push_back(0.8 + 0.02 * x.back());
  const SaturatingFit fit = FitSaturatingCurve(x, y, {.min_value = 0, .max_value = 1});
  EXPECT_LE(fit.asymptote, 1.0);
  EXPECT_NEAR(fit.asymptote, 1.0, 1e-6);
  // An exponential with a = 1 and tau of several hours follows the line closely on [0, 3] h.
  EXPECT_GT(fit.tau, 5.0);
  EXPECT_LT(fit.rms, 0.002);
  EXPECT_NEAR(fit.initial, 0.8, 0.002);
}

TEST(FitSaturatingCurve, RejectsBadInput) {
  EXPECT_THROW(FitSaturatingCurve({0, 1}, {0.5, 0.6}), std::invalid_argument);
  EXPECT_THROW(FitSaturatingCurve({0, 1, 2}, {0.5, 0.6}), std::invalid_argument);
  EXPECT_THROW(FitSaturatingCurve({0, 1, NAN}, {0.5, 0.6, 0.7}), std::invalid_argument);
}

}  // namespace
}  // namespace onral::plan
