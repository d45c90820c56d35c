#include "plan/experiment/belief_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace onral::plan {
namespace {

TEST(Calibration, BinsAndErrorOfAHandCase) {
  // Bin 9: 0.95, 0.95, 1.0 with two right; bin 6: 0.6 and 0.65 with one right; bin 5: 0.5.
  const std::vector<double> beliefs = {0.95, 0.6, 1.0, 0.65, 0.95, 0.5};
  const std::vector<bool> correct = {true, true, false, false, true, true};
  const auto bins = CalibrationBins(beliefs, correct);
  ASSERT_EQ(bins.size(), 3u);
  EXPECT_EQ(bins[0].bin, 5);
  EXPECT_EQ(bins[0].count, 1);
  EXPECT_DOUBLE_EQ(bins[0].mean_belief, 0.5);
  EXPECT_DOUBLE_EQ(bins[0].accuracy, 1.0);
  EXPECT_EQ(bins[1].bin, 6);
  EXPECT_EQ(bins[1].count, 2);
  EXPECT_DOUBLE_EQ(bins[1].mean_belief, 0.625);
  EXPECT_DOUBLE_EQ(bins[1].accuracy, 0.5);
  EXPECT_EQ(bins[2].bin, 9);  // 1.0 falls in the last, closed bin
  EXPECT_EQ(bins[2].count, 3);
  EXPECT_NEAR(bins[2].mean_belief, 2.9 / 3, 1e-12);
  EXPECT_NEAR(bins[2].accuracy, 2.0 / 3, 1e-12);
  // (1 * 0.5 + 2 * 0.125 + 3 * (2.9 - 2) / 3) / 6
  EXPECT_NEAR(ExpectedCalibrationError(bins), (0.5 + 0.25 + 0.9) / 6, 1e-12);
  EXPECT_EQ(ExpectedCalibrationError({}), 0);
  EXPECT_THROW(CalibrationBins({0.5}, {}), std::invalid_argument);
  EXPECT_THROW(CalibrationBins({1.5}, {true}), std::invalid_argument);
  EXPECT_THROW(CalibrationBins({0.5}, {true}, 0), std::invalid_argument);
}

TEST(Calibration, CalibratedBeliefsHaveSmallError) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<double> beliefs;
  std::vector<bool> correct;
  for (int t = 0; t < 20000; ++t) {
    const double b = 0.5 + 0.5 * unit(rng);
    beliefs.push_back(b);
    correct.push_back(unit(rng) < b);
  }
  EXPECT_LT(ExpectedCalibrationError(CalibrationBins(beliefs, correct)), 0.02);
  for (std::size_t t = 0; t < correct.size(); ++t) correct[t] = unit(rng) < 0.6;  // overconfident
  EXPECT_GT(ExpectedCalibrationError(CalibrationBins(beliefs, correct)), 0.1);
}

learn::ObservationModelEntry Entry(const std::string& behavior, double tp, double fp, double fn,
                                   double tn) {
  learn::ObservationModelEntry e;
  e.attribute = "red";
  e.behavior = behavior;
  e.tp = tp, e.fp = fp, e.fn = fn, e.tn = tn;
  e.n_labeled = 7;
  return e;
}

TEST(Calibration, ShrinkageDrawsNoisyRatesToThePooledRate) {
  // Rates that differ by no more than binomial noise all become the pooled rate.
  learn::ObservationModel noisy;
  noisy.entries = {Entry("look", 16, 4, 4, 16), Entry("grasp", 14, 6, 6, 14),
                   Entry("lift", 15, 5, 5, 15)};
  const auto shrunk = ShrinkObservationModel(noisy);
  for (const auto& e : shrunk.entries) {
    EXPECT_NEAR(e.Probability(true, true), 0.75, 1e-9) << e.behavior;
    EXPECT_NEAR(e.Probability(false, false), 0.75, 1e-9) << e.behavior;
    EXPECT_NEAR(e.tp + e.fn, 20, 1e-9);
    EXPECT_EQ(e.n_labeled, 7);
  }
  // Rates far apart beyond noise keep their order and move a little toward the pool.
  learn::ObservationModel apart;
  apart.entries = {Entry("look", 190, 10, 10, 190), Entry("grasp", 100, 100, 100, 100),
                   Entry("lift", 120, 80, 80, 120)};
  const auto kept = ShrinkObservationModel(apart);
  const double look = kept.entries[0].Probability(true, true),
               grasp = kept.entries[1].Probability(true, true);
  EXPECT_LT(look, 0.95);
  EXPECT_GT(look, 0.9);
  EXPECT_GT(grasp, 0.5);
  EXPECT_LT(grasp, 0.55);
}

TEST(Calibration, TemperingMixesWithAFairCoin) {
  learn::ObservationModel theta;
  theta.entries = {Entry("look", 9, 2, 1, 8)};
  const auto same = TemperObservationModel(theta, 1);
  EXPECT_NEAR(same.entries[0].Probability(true, true), 0.9, 1e-12);
  const auto half = TemperObservationModel(theta, 0.5);
  EXPECT_NEAR(half.entries[0].Probability(true, true), 0.5 * 0.9 + 0.25, 1e-12);
  EXPECT_NEAR(half.entries[0].Probability(false, false), 0.5 * 0.8 + 0.25, 1e-12);
  const auto coin = TemperObservationModel(theta, 0);
  EXPECT_NEAR(coin.entries[0].Probability(true, false), 0.5, 1e-12);
  EXPECT_THROW(TemperObservationModel(theta, 1.1), std::invalid_argument);
}

TEST(Calibration, PosteriorFollowsBayes) {
  LabeledEvidence e;
  e.prior = {0.75, 0.25};
  e.likelihoods = {{{0.2, 0.9}}};  // P(z | y = 0) = 0.2, P(z | y = 1) = 0.9
  const auto post = TemperedPosterior(e, 1);
  EXPECT_NEAR(post[1], 0.25 * 0.9 / (0.25 * 0.9 + 0.75 * 0.2), 1e-12);
  const auto prior_only = TemperedPosterior(e, 0);
  EXPECT_NEAR(prior_only[1], 0.25, 1e-12);
  EXPECT_EQ(FitReliability({}), 1);
}

// A wrong answer is evidence too: told only that the answer was wrong, the fit lowers the
// reliability of observations that pointed to it.
TEST(Calibration, WrongAnswersLowerTheReliability) {
  LabeledEvidence right, wrong;
  right.prior = wrong.prior = {0.25, 0.25, 0.25, 0.25};  // N = 2
  right.likelihoods =
      wrong.likelihoods = {{{0.2, 0.8}, {0.2, 0.8}}};  // z = (1, 1) under 0.8 classifiers
  right.answer = wrong.answer = 3;
  right.correct = true;
  wrong.correct = false;
  std::vector<LabeledEvidence> mostly_right(4, right), half(2, right);
  mostly_right.push_back(wrong);
  half.insert(half.end(), 2, wrong);
  EXPECT_EQ(FitReliability(std::vector<LabeledEvidence>(5, right)), 1);
  EXPECT_GT(FitReliability(mostly_right), FitReliability(half));
  EXPECT_LT(FitReliability(half), 1);
}

// Evidence whose observations err together (one draw per trial, repeated) is worth one
// observation: the fitted reliability falls well below 1; independent evidence keeps it high.
TEST(Calibration, FittedReliabilitySeesCorrelatedRepeats) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<LabeledEvidence> correlated, independent;
  for (int t = 0; t < 2000; ++t) {
    const int y = unit(rng) < 0.5;
    LabeledEvidence c, i;
    c.prior = i.prior = {0.5, 0.5};
    c.answer = i.answer = y;  // the answer y was right
    const bool once = (unit(rng) < 0.8) ? y : !y;
    for (int k = 0; k < 4; ++k) {
      const bool z = (unit(rng) < 0.8) ? y : !y;
      c.likelihoods.push_back({{once ? 0.2 : 0.8, once ? 0.8 : 0.2}});
      i.likelihoods.push_back({{z ? 0.2 : 0.8, z ? 0.8 : 0.2}});
    }
    correlated.push_back(c);
    independent.push_back(i);
  }
  const double r_correlated = FitReliability(correlated),
               r_independent = FitReliability(independent);
  EXPECT_LT(r_correlated, 0.6);
  EXPECT_GT(r_independent, 0.85);
}

}  // namespace
}  // namespace onral::plan
