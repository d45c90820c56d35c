#include "learn/learn_cache.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "learn/cross_validation.h"
#include "learn/models.h"
#include "test_data.h"

namespace onral::learn {
namespace {

// Three behaviors of one modality each, `objects` objects with `trials` trials; attribute
// "a" (object % 3 == 0) is sensed by lift, "b" (object % 2 == 0) by shake, look senses none.
// The last two objects were never shaken: a run of shake alone would deal other folds.
Dataset ThreeBehaviors(int objects, int trials, std::uint64_t seed = 3) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.6);
  Dataset dataset;
  dataset.attributes = {"a", "b"};
  for (const std::string behavior : {"lift", "look", "shake"}) {
    BehaviorData data;
    data.behavior = behavior;
    data.modalities = {"f"};
    data.widths = {2};
    data.values.resize(1);
    data.present.resize(1);
    data.labels.resize(2);
    dataset.behaviors.push_back(data);
  }
  for (int o = 0; o < objects; ++o) {
    for (int t = 1; t <= trials; ++t) {
      for (auto& data : dataset.behaviors) {
        if (data.behavior == "shake" && o >= objects - 2) continue;
        const bool a = o % 3 == 0, b = o % 2 == 0;
        const double signal = data.behavior == "lift"    ? (a ? 1.0 : -1.0)
                              : data.behavior == "shake" ? (b ? 1.0 : -1.0)
                                                         : 0.0;
        const double row[2] = {signal + noise(rng), noise(rng)};
        AddInstance(&data, "object" + std::to_string(o), t, {std::span<const double>(row, 2)},
                    {a, b});
      }
    }
  }
  return dataset;
}

void ExpectSameScores(const CrossValidationResult& got, const CrossValidationResult& want) {
  auto same = [](const std::vector<Score>& x, const std::vector<Score>& y) {
    ASSERT_EQ(x.size(), y.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_EQ(x[i].behavior, y[i].behavior) << i;
      EXPECT_EQ(x[i].context, y[i].context) << i;
      EXPECT_EQ(x[i].attribute, y[i].attribute) << i;
      EXPECT_EQ(x[i].confusion.tp, y[i].confusion.tp) << x[i].context << " " << x[i].attribute;
      EXPECT_EQ(x[i].confusion.fp, y[i].confusion.fp) << x[i].context << " " << x[i].attribute;
      EXPECT_EQ(x[i].confusion.fn, y[i].confusion.fn) << x[i].context << " " << x[i].attribute;
      EXPECT_EQ(x[i].confusion.tn, y[i].confusion.tn) << x[i].context << " " << x[i].attribute;
      EXPECT_DOUBLE_EQ(x[i].kappa, y[i].kappa);
      EXPECT_EQ(x[i].n, y[i].n);
      EXPECT_EQ(x[i].num_objects, y[i].num_objects);
    }
  };
  same(got.contexts, want.contexts);
  same(got.behaviors, want.behaviors);
}

std::vector<std::string> Recomputed(const CachedCrossValidation& cv) {
  std::vector<std::string> names;
  for (const auto& c : cv.changes)
    if (c.recomputed) names.push_back(c.behavior);
  return names;
}

LearnOptions Options() {
  LearnOptions options;
  options.num_threads = 2;
  return options;
}

TEST(LearnCacheTest, SecondRunReusesEverythingAndEqualsAFullRun) {
  const auto cache = testing::Scratch("learn_cache_reuse");
  const Dataset dataset = ThreeBehaviors(15, 3);
  const auto full = CrossValidate(dataset, {0, 1}, Options());
  const auto first = CrossValidateCached(dataset, {0, 1}, Options(), cache);
  EXPECT_EQ(Recomputed(first), (std::vector<std::string>{"lift", "look", "shake"}));
  EXPECT_FALSE(first.folds_changed);
  EXPECT_EQ(first.folds, FoldsComparison::kFirstRun);
  EXPECT_NE(FormatLearnChanges(first, nullptr)
                .find("folds: first run (no earlier fold assignment in learn_cache/)\n"),
            std::string::npos)
      << FormatLearnChanges(first, nullptr);
  ExpectSameScores(first.cv, full);
  EXPECT_TRUE(std::filesystem::exists(cache / "lift.key"));
  const auto second = CrossValidateCached(dataset, {0, 1}, Options(), cache);
  EXPECT_TRUE(Recomputed(second).empty());
  ExpectSameScores(second.cv, full);
  // The learned signal is real, so the comparison is not between two empty results.
  EXPECT_GT(full.contexts[0].kappa, 0.7);  // lift_f on "a"
}

TEST(LearnCacheTest, NewTrialOfAKnownObjectRecomputesOnlyItsBehavior) {
  const auto cache = testing::Scratch("learn_cache_trial");
  Dataset dataset = ThreeBehaviors(15, 3);
  CrossValidateCached(dataset, {0, 1}, Options(), cache);
  const double row[2] = {1.2, 0.1};
  AddInstance(&dataset.behaviors[2], "object0", 4, {std::span<const double>(row, 2)}, {1, 1});
  const auto again = CrossValidateCached(dataset, {0, 1}, Options(), cache);
  EXPECT_EQ(Recomputed(again), (std::vector<std::string>{"shake"}));
  EXPECT_FALSE(again.folds_changed);
  ASSERT_EQ(again.changes.size(), 3u);
  EXPECT_EQ(again.changes[2].new_trials,
            (std::vector<std::pair<std::string, int>>{{"object0", 4}}));
  EXPECT_TRUE(again.changes[0].new_trials.empty());
  ExpectSameScores(again.cv, CrossValidate(dataset, {0, 1}, Options()));
  const std::string text = FormatLearnChanges(again, nullptr);
  EXPECT_NE(text.find("folds: unchanged since the last run\n"), std::string::npos) << text;
  EXPECT_NE(text.find("cross-validation recomputed: shake\n"), std::string::npos) << text;
  EXPECT_NE(text.find("cross-validation reused: lift look\n"), std::string::npos) << text;
  EXPECT_NE(text.find("shake: 1 new trial (object0 trial_4)\n"), std::string::npos) << text;
}

TEST(LearnCacheTest, NewObjectChangesTheFoldsAndRecomputesEverything) {
  const auto cache = testing::Scratch("learn_cache_object");
  CrossValidateCached(ThreeBehaviors(15, 3), {0, 1}, Options(), cache);
  const Dataset more = ThreeBehaviors(16, 3);
  const auto again = CrossValidateCached(more, {0, 1}, Options(), cache);
  EXPECT_TRUE(again.folds_changed);
  EXPECT_EQ(again.folds, FoldsComparison::kChanged);
  EXPECT_NE(FormatLearnChanges(again, nullptr).find("folds: changed (new or relabeled objects"),
            std::string::npos);
  EXPECT_EQ(Recomputed(again).size(), 3u);
  ExpectSameScores(again.cv, CrossValidate(more, {0, 1}, Options()));
}

TEST(LearnCacheTest, ChangedOptionsOrAttributesOrDamagedFilesRecompute) {
  const auto cache = testing::Scratch("learn_cache_options");
  const Dataset dataset = ThreeBehaviors(12, 2);
  CrossValidateCached(dataset, {0, 1}, Options(), cache);
  LearnOptions other = Options();
  other.svm.c = 1.0;
  EXPECT_EQ(Recomputed(CrossValidateCached(dataset, {0, 1}, other, cache)).size(), 3u);
  EXPECT_EQ(Recomputed(CrossValidateCached(dataset, {0}, other, cache)).size(), 3u);
  std::ofstream(cache / "look.cv.csv") << "garbage\n";
  EXPECT_EQ(Recomputed(CrossValidateCached(dataset, {0}, other, cache)),
            (std::vector<std::string>{"look"}));
}

TEST(LearnCacheTest, ModelsOfUnchangedBehaviorsAreReusedAndPredictAsRetrained) {
  const auto dir = testing::Scratch("learn_cache_models");
  Dataset dataset = ThreeBehaviors(15, 3);
  auto run = [&](ModelReuse* reuse) {
    const auto cv = CrossValidateCached(dataset, {0, 1}, Options(), dir / "learn_cache");
    ModelSet models = TrainModelsCached(dataset, {0, 1}, cv, Options(), dir / "models",
                                        dir / "learn_cache", reuse);
    std::filesystem::remove_all(dir / "models");
    SaveModels(models, dir / "models");
    RecordModels(models, cv.keys, dir / "learn_cache");
    return models;
  };
  ModelReuse first, second, third;
  run(&first);
  EXPECT_EQ(first.trained.size(), 3u);
  run(&second);
  EXPECT_EQ(second.reused, (std::vector<std::string>{"lift", "look", "shake"}));
  const double row[2] = {-1.1, 0.3};
  AddInstance(&dataset.behaviors[0], "object1", 4, {std::span<const double>(row, 2)}, {0, 0});
  const ModelSet models = run(&third);
  EXPECT_EQ(third.trained, (std::vector<std::string>{"lift"}));
  EXPECT_EQ(third.reused, (std::vector<std::string>{"look", "shake"}));
  // The reused shake model predicts as a freshly trained one on every instance.
  const ModelSet fresh =
      TrainModels(dataset, {0, 1}, CrossValidate(dataset, {0, 1}, Options()), Options());
  const auto& shake = dataset.behaviors[2];
  for (std::size_t i = 0; i < shake.num_instances(); ++i) {
    for (std::size_t s = 0; s < 2; ++s) {
      EXPECT_EQ(models.fused[2][s].Predict({shake.row(0, i)}),
                fresh.fused[2][s].Predict({shake.row(0, i)}))
          << i;
    }
  }
}

}  // namespace
}  // namespace onral::learn
