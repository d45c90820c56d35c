#include "learn/cross_validation.h"

#include <gtest/gtest.h>

#include "learn/artefacts.h"
#include "test_data.h"

namespace onral::learn {
namespace {

// Each object has one random feature vector, repeated in all its trials, and a random label
// unrelated to it. A classifier that saw an object's other trials in training would
// memorise it (RBF, large C): kappa near 1. With object-grouped folds it cannot: kappa ~ 0.
TEST(CrossValidationTest, NoObjectInBothTrainingAndTestFolds) {
  std::mt19937_64 rng(11);
  std::vector<std::vector<double>> features(40, std::vector<double>(8));
  std::vector<bool> label(40);
  std::normal_distribution<double> normal;
  for (int o = 0; o < 40; ++o) {
    for (double& v : features[o]) v = normal(rng);
    label[o] = rng() % 2;
  }
  const Dataset dataset = testing::MakeDataset(
      40, 5, 8, [&](int o) { return label[o]; },
      [&](int o, int, std::size_t j) { return features[o][j]; });
  LearnOptions options;
  options.svm.kernel = KernelType::kRbf;
  options.svm.c = 1000;
  options.svm.gamma = 2.0;
  const auto result = CrossValidate(dataset, {0}, options);
  ASSERT_EQ(result.contexts.size(), 1u);
  EXPECT_EQ(result.contexts[0].n, 200);
  EXPECT_LT(result.contexts[0].kappa, 0.3);
  EXPECT_EQ(result.contexts[0].num_objects, 40);
}

TEST(CrossValidationTest, LearnableAttributeScoresHighAndSameForAnyThreadCount) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  const Dataset dataset = testing::MakeDataset(
      30, 3, 4, [](int o) { return o % 3 == 0; },
      [&](int o, int, std::size_t j) {
        return (j == 0 ? (o % 3 == 0 ? 2.0 : -2.0) : 0.0) + normal(rng);
      });
  LearnOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const auto a = CrossValidate(dataset, {0}, one);
  const auto b = CrossValidate(dataset, {0}, two);
  EXPECT_GT(a.contexts[0].kappa, 0.8);
  EXPECT_EQ(a.contexts[0].confusion.tp, b.contexts[0].confusion.tp);
  EXPECT_EQ(a.contexts[0].confusion.fp, b.contexts[0].confusion.fp);
  EXPECT_EQ(a.behaviors[0].confusion.tn, b.behaviors[0].confusion.tn);
}

// One positive object among six, three folds: when its fold is tested, the training folds
// hold negatives only. That must train a constant classifier, not crash, and Theta stays
// strictly inside (0, 1) by add-one smoothing.
TEST(CrossValidationTest, FoldWithOneClassGivesSmoothedMatrix) {
  const Dataset dataset = testing::MakeDataset(
      6, 2, 2, [](int o) { return o == 0; },
      [](int o, int t, std::size_t j) { return o + 0.1 * t + j; });
  LearnOptions options;
  options.folds.num_folds = 3;
  const auto result = CrossValidate(dataset, {0}, options);
  EXPECT_EQ(result.contexts[0].n, 12);
  EXPECT_EQ(result.contexts[0].confusion.Total(), 12);
  EXPECT_EQ(result.contexts[0].confusion.tp, 0);  // the lone positive is never predicted
  const auto theta = BuildObservationModel(dataset, result, {"a"});
  ASSERT_EQ(theta.entries.size(), 1u);
  for (bool y : {false, true}) {
    for (bool z : {false, true}) {
      EXPECT_GT(theta.entries[0].Probability(y, z), 0.0);
      EXPECT_LT(theta.entries[0].Probability(y, z), 1.0);
    }
  }
  EXPECT_EQ(theta.entries[0].n_labeled, 12);
}

TEST(ObservationModelTest, ChanceFloorRemovesReverseEvidence) {
  Dataset dataset = testing::MakeDataset(
      2, 1, 1, [](int o) { return o == 0; }, [](int, int, std::size_t) { return 0.0; });
  CrossValidationResult cv;
  Score score;
  score.behavior = "look";
  score.attribute = "a";
  score.confusion = {2, 8, 8, 2};  // kappa -0.6: predictions anti-correlated with the truth
  score.kappa = score.confusion.Kappa();
  cv.behaviors.push_back(score);
  const auto floored = BuildObservationModel(dataset, cv, {"a"});
  // Independent truth and prediction: 10 * 10 / 20 = 5 each, plus one.
  EXPECT_DOUBLE_EQ(floored.entries[0].tp, 6);
  EXPECT_DOUBLE_EQ(floored.entries[0].fp, 6);
  EXPECT_DOUBLE_EQ(floored.entries[0].Probability(true, true),
                   floored.entries[0].Probability(false, true));
  EXPECT_DOUBLE_EQ(floored.entries[0].kappa, score.kappa);  // the file still says what CV saw
  const auto raw = BuildObservationModel(dataset, cv, {"a"}, {.chance_floor = false});
  EXPECT_DOUBLE_EQ(raw.entries[0].tp, 3);
  EXPECT_DOUBLE_EQ(raw.entries[0].fn, 9);
}

TEST(CrossValidationTest, SingleLabeledObjectGivesEmptyCounts) {
  Dataset dataset = testing::MakeDataset(
      3, 2, 1, [](int) { return true; }, [](int o, int, std::size_t) { return o; });
  for (std::size_t i = 2; i < 6; ++i)
    dataset.behaviors[0].labels[0][i] = -1;  // only object0 labeled
  const auto result = CrossValidate(dataset, {0}, {});
  EXPECT_EQ(result.contexts[0].n, 0);
  EXPECT_EQ(result.behaviors[0].confusion.Smoothed().tp, 1);
}

// Two modalities: one informative, one noise. The fused vote must follow the informative one
// (its weight is its kappa on the training folds; noise has kappa ~ 0).
TEST(CrossValidationTest, FusionFollowsTheInformativeContext) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal;
  Dataset dataset = testing::MakeDataset(
      30, 2, 1, [](int o) { return o % 2 == 0; },
      [&](int o, int, std::size_t) { return (o % 2 == 0 ? 1.5 : -1.5) + 0.5 * normal(rng); });
  auto& data = dataset.behaviors[0];
  data.modalities.push_back("audio");
  data.widths.push_back(1);
  data.present.push_back(std::vector<std::uint8_t>(data.num_instances(), 1));
  std::vector<double> noise(data.num_instances());
  for (double& v : noise) v = normal(rng);
  data.values.push_back(noise);
  const auto result = CrossValidate(dataset, {0}, {});
  ASSERT_EQ(result.contexts.size(), 2u);
  EXPECT_GT(result.contexts[0].kappa, 0.8);
  EXPECT_GT(result.behaviors[0].kappa, result.contexts[0].kappa - 0.05);
}

}  // namespace
}  // namespace onral::learn
