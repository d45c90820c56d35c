#include "plan/experiment/loop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <set>

#include "plan/experiment/output.h"
#include "tests/plan/experiment/experiment_test_dataset.h"

namespace onral::plan {
namespace {

const std::vector<std::string> kAttributes = {"heavy", "red", "soft"};

LoopOptions SmallOptions(Strategy strategy, int n) {
  LoopOptions o;
  o.strategy = strategy;
  o.attributes_per_query = n;
  o.num_batches = 2;
  o.trials_per_batch = 12;
  o.num_test_trials = 60;
  o.costs = testing::SmallCosts();
  o.budget_seconds = n == 1 ? 12 : 20;
  o.itrs = {.alpha = 4, .beta = 40, .delta = 1000};
  o.solver.max_iterations = 10;
  o.solver.max_seconds = 3600;  // ended by iterations only, on any machine
  o.learn.folds.num_folds = 3;
  o.learn.nested_fusion_weights = false;
  o.seed = 5;
  o.merge_repeated_recordings = false;  // the checks below follow every sensed instance
  return o;
}

std::string Outputs(const LoopResult& r) {
  const nlohmann::json provenance = {{"test", true}};
  return FormatCurveCsv(r, provenance) + FormatAttributeCsv(r, provenance) +
         FormatTrialsJsonl(r, provenance);
}

TEST(OnralLoop, SameSeedGivesByteIdenticalOutputsWithOneOrTwoThreads) {
  const auto recorded = testing::SmallRecordedDataset();
  for (Strategy s : {Strategy::kItrs, Strategy::kRandomLegal}) {
    LoopOptions o = SmallOptions(s, 1);
    o.num_threads = 1;
    const std::string one = Outputs(RunOnralLoop(recorded, kAttributes, o));
    o.num_threads = 2;
    const std::string two = Outputs(RunOnralLoop(recorded, kAttributes, o));
    EXPECT_EQ(one, two) << StrategyName(s);
    o.seed = 6;
    EXPECT_NE(one, Outputs(RunOnralLoop(recorded, kAttributes, o))) << "another seed, another run";
  }
}

TEST(OnralLoop, SplitsObjectsIntoDisjointThirds) {
  const auto r =
      RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, SmallOptions(Strategy::kItrs, 1));
  EXPECT_EQ(r.pretraining_objects.size(), 6u);
  EXPECT_EQ(r.training_objects.size(), 6u);
  EXPECT_EQ(r.testing_objects.size(), 6u);
  std::set<std::string> all(r.pretraining_objects.begin(), r.pretraining_objects.end());
  all.insert(r.training_objects.begin(), r.training_objects.end());
  all.insert(r.testing_objects.begin(), r.testing_objects.end());
  EXPECT_EQ(all.size(), 18u);
  // Pretraining: 5 behaviors x 6 objects, costs 0.5 + 4.5 + 2.6 + 2.6 + 4.5 = 14.7 s each.
  EXPECT_NEAR(r.pretraining_cost_hours, 6 * 14.7 / 3600, 1e-12);
  ASSERT_EQ(r.curve.size(), 3u);
  EXPECT_EQ(r.curve[0].training_cost_hours, 0);
  const std::set<std::string> training(r.training_objects.begin(), r.training_objects.end());
  double seconds = 0;
  for (const auto& t : r.trials) {
    EXPECT_EQ(t.phase, "train");
    EXPECT_TRUE(training.count(t.object)) << t.object;
    EXPECT_EQ(t.beliefs.size(), t.actions.size())
        << "one belief before each action, report included";
    seconds += t.cost;
  }
  EXPECT_EQ(r.trials.size(), 24u);
  EXPECT_NEAR(r.curve.back().training_cost_hours, seconds / 3600, 1e-9);
}

// observation_checks count exactly the test trials' sensed observations by truth and z; the
// majority rate is that of the test queries' truths; Theta is the batch's (smoothed counts).
TEST(OnralLoop, ObservationChecksCountTheTestObservations) {
  for (int n : {1, 2}) {
    LoopOptions o = SmallOptions(Strategy::kRepeatedAssembly, n);
    o.keep_test_trials = true;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    for (const auto& point : r.curve) {
      std::map<std::pair<std::string, std::string>, std::array<int, 4>> expected;  // tp fp fn tn
      std::map<std::vector<std::string>, std::map<int, int>> truths;
      int tests = 0;
      for (const auto& t : r.trials) {
        if (t.phase != "test" || t.batch != point.batch) continue;
        ++tests;
        ++truths[t.query][t.truth];
        for (std::size_t k = 0; k < t.observations.size(); ++k) {
          if (t.recorded_trials[k] < 0) continue;
          for (int i = 0; i < n; ++i) {
            const bool y = (t.truth >> i) & 1, z = t.observations[k][2 + i] == '1';
            ++expected[{t.query[i], t.actions[k]}][y ? (z ? 0 : 2) : (z ? 1 : 3)];
          }
        }
      }
      ASSERT_EQ(tests, o.num_test_trials);
      EXPECT_EQ(point.observation_checks.size(), kAttributes.size() * 5)
          << "every (attribute, behavior)";
      for (const auto& c : point.observation_checks) {
        EXPECT_GE(c.theta.tp, 1) << "smoothed";
        const std::array<int, 4> got{c.test_tp, c.test_fp, c.test_fn, c.test_tn};
        const auto it = expected.find({c.theta.attribute, c.theta.behavior});
        const std::array<int, 4> want =
            it == expected.end() ? std::array<int, 4>{0, 0, 0, 0} : it->second;
        EXPECT_EQ(got, want) << c.theta.attribute << " " << c.theta.behavior << " N=" << n;
      }
      int majority = 0;
      for (const auto& [query, counts] : truths) {
        int best = 0;
        for (const auto& [y, count] : counts) best = std::max(best, count);
        majority += best;
      }
      EXPECT_DOUBLE_EQ(r.majority_rate, static_cast<double>(majority) / tests);
    }
    EXPECT_GT(r.majority_rate, 0.25);
  }
}

// Checks that the instances after pretraining are the training trials' sensed trials, in order,
// labeled as the feedback rule says. Returns the number of labeled training instances.
int CheckFeedback(const LoopResult& r, int n) {
  const auto recorded = testing::SmallRecordedDataset();
  const std::set<std::string> pre(r.pretraining_objects.begin(), r.pretraining_objects.end());
  std::map<std::string, std::size_t> next;  // behavior -> next instance after pretraining
  for (const auto& data : r.dataset.behaviors) {
    std::size_t i = 0;
    while (i < data.num_instances() && pre.count(data.object[i])) {
      for (int a = 0; a < 3; ++a)
        EXPECT_GE(data.labels[a][i], 0) << "pretraining is labeled for every attribute";
      ++i;
    }
    next[data.behavior] = i;
  }
  int labeled = 0;
  for (const auto& t : r.trials) {
    for (std::size_t k = 0; k < t.recorded_trials.size(); ++k) {
      if (t.recorded_trials[k] < 0) continue;
      const int b = r.dataset.BehaviorIndex(t.actions[k]);
      const auto& data = r.dataset.behaviors[b];
      const std::size_t i = next[t.actions[k]]++;
      EXPECT_EQ(data.object[i], t.object);
      EXPECT_EQ(data.trial[i], recorded.behaviors[b].trial[t.recorded_trials[k]]);
      for (int a = 0; a < 3; ++a) {
        const auto q = std::find(t.query.begin(), t.query.end(), kAttributes[a]);
        const bool learned = q != t.query.end() && (n == 1 || t.correct);
        const int expected = learned ? (t.truth >> (q - t.query.begin())) & 1 : -1;
        EXPECT_EQ(data.labels[a][i], expected)
            << t.object << " " << kAttributes[a] << " correct=" << t.correct;
        labeled += learned;
      }
    }
  }
  for (const auto& data : r.dataset.behaviors) EXPECT_EQ(next[data.behavior], data.num_instances());
  return labeled;
}

TEST(OnralLoop, TwoAttributeFeedbackLabelsOnlyRightAnswers) {
  LoopOptions o = SmallOptions(Strategy::kRandomLegal, 2);
  o.keep_dataset = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  int right = 0, wrong = 0;
  for (const auto& t : r.trials) (t.correct ? right : wrong)++;
  ASSERT_GT(right, 0);
  ASSERT_GT(wrong, 0) << "the rule is only tested when some answers are wrong";
  EXPECT_GT(CheckFeedback(r, 2), 0);
}

TEST(OnralLoop, OneAttributeFeedbackAlwaysLabelsTheQueriedAttribute) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.keep_dataset = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  EXPECT_GT(CheckFeedback(r, 1), 0);
}

TEST(OnralLoop, RandomLegalNeverExceedsItsBudget) {
  for (int n : {1, 2}) {
    LoopOptions o = SmallOptions(Strategy::kRandomLegal, n);
    o.keep_test_trials = true;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    ASSERT_EQ(r.trials.size(), 24u + 3 * 60u);
    double largest = 0;
    for (const auto& t : r.trials) {
      EXPECT_LE(t.cost, o.budget_seconds);
      EXPECT_EQ(t.actions.front(), "look") << "only look is legal on an unseen object";
      EXPECT_EQ(t.actions.back().rfind("report_", 0), 0u);
      EXPECT_TRUE(t.forced) << "Random Legal reports only when the budget stops it";
      largest = std::max(largest, t.cost);
    }
    EXPECT_GT(largest, o.budget_seconds - 4.5) << "it explores up to the budget";
  }
}

TEST(OnralLoop, EvaluationNeverAddsData) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.keep_dataset = true;
  o.num_test_trials = 0;
  const auto without = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  o.num_test_trials = 150;
  const auto with = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  const nlohmann::json p = {};
  EXPECT_EQ(FormatTrialsJsonl(without, p), FormatTrialsJsonl(with, p)) << "same training trials";
  ASSERT_EQ(without.final_instances, with.final_instances);
  std::size_t sensed = 0;
  for (const auto& t : with.trials) {
    for (long i : t.recorded_trials) sensed += i >= 0;
  }
  EXPECT_EQ(with.final_instances, 5u * 6u + sensed) << "pretraining + what training sensed";
  for (std::size_t b = 0; b < with.dataset.behaviors.size(); ++b) {
    EXPECT_EQ(with.dataset.behaviors[b].object, without.dataset.behaviors[b].object);
    EXPECT_EQ(with.dataset.behaviors[b].labels, without.dataset.behaviors[b].labels);
  }
}

TEST(OnralLoop, PolicyStrategiesReportAndLearn) {
  for (Strategy s : {Strategy::kRepeatedAssembly, Strategy::kItrs}) {
    LoopOptions o = SmallOptions(s, 1);
    o.num_test_trials = 200;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    for (const auto& t : r.trials) {
      EXPECT_EQ(t.actions.back().rfind("report_", 0), 0u);
      EXPECT_EQ(t.answer == t.truth, t.correct);
    }
    // Features carry the attributes: far better than chance (1/2) after training.
    EXPECT_GT(r.curve.back().test_accuracy, 0.7) << StrategyName(s);
    EXPECT_EQ(r.curve[0].num_solves, 3) << "one POMDP per one-attribute query";
  }
}

// ISPY32 labels only some attributes of each object: such objects take part, and their
// queries are drawn among the attributes they have labels for.
TEST(OnralLoop, PartiallyLabeledObjectsAreQueriedOnTheirLabeledAttributes) {
  auto recorded = testing::SmallRecordedDataset();
  const std::set<std::string> no_red = {"obj10", "obj11", "obj12", "obj13", "obj14", "obj15"};
  for (auto& data : recorded.behaviors) {
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      if (no_red.count(data.object[i])) data.labels[1][i] = -1;  // "red" unknown
    }
  }
  for (int n : {1, 2}) {
    LoopOptions o = SmallOptions(Strategy::kRandomLegal, n);
    o.keep_test_trials = true;
    const auto r = RunOnralLoop(recorded, kAttributes, o);
    EXPECT_EQ(r.pretraining_objects.size() + r.training_objects.size() + r.testing_objects.size(),
              18u);
    int on_partial = 0;
    for (const auto& t : r.trials) {
      if (!no_red.count(t.object)) continue;
      ++on_partial;
      EXPECT_EQ(std::count(t.query.begin(), t.query.end(), "red"), 0)
          << t.object << " has no red label";
    }
    EXPECT_GT(on_partial, 0) << "partially labeled objects take part";
  }
}

TEST(OnralLoop, RepeatedRecordingsMergeIntoOneLabeledInstance) {
  LoopOptions o = SmallOptions(Strategy::kRandomLegal, 1);
  o.keep_dataset = true;
  o.merge_repeated_recordings = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  const auto recorded = testing::SmallRecordedDataset();
  std::size_t sensed = 0;
  for (const auto& t : r.trials) {
    for (std::size_t k = 0; k < t.recorded_trials.size(); ++k) {
      if (t.recorded_trials[k] < 0) continue;
      ++sensed;
      const int b = r.dataset.BehaviorIndex(t.actions[k]);
      const auto& data = r.dataset.behaviors[b];
      const int trial = recorded.behaviors[b].trial[t.recorded_trials[k]];
      int copies = 0;
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        if (data.object[i] != t.object || data.trial[i] != trial) continue;
        ++copies;
        const int a = static_cast<int>(
            std::find(kAttributes.begin(), kAttributes.end(), t.query[0]) - kAttributes.begin());
        EXPECT_EQ(data.labels[a][i], t.truth & 1) << "the feedback reaches the merged instance";
      }
      EXPECT_EQ(copies, 1) << t.object << " " << t.actions[k] << " trial " << trial;
    }
  }
  EXPECT_LT(r.final_instances, 5u * 6u + sensed) << "Random Legal repeats recordings; they merge";
}

// Frozen perception: the training trials run (and cost) but add nothing; Theta and the
// dataset stay those of pretraining.
TEST(OnralLoop, RandomLegalOfflineNeverRetrains) {
  LoopOptions o = SmallOptions(Strategy::kRandomLegalOffline, 1);
  o.keep_dataset = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  EXPECT_EQ(r.final_instances, 5u * 6u) << "pretraining only";
  EXPECT_EQ(r.trials.size(), 24u);
  EXPECT_GT(r.curve.back().training_cost_hours, 0);
  ASSERT_EQ(r.curve.size(), 3u);
  for (const auto& point : r.curve) {
    ASSERT_EQ(point.observation_checks.size(), r.curve[0].observation_checks.size());
    for (std::size_t k = 0; k < point.observation_checks.size(); ++k) {
      const auto &e = point.observation_checks[k].theta,
                 &e0 = r.curve[0].observation_checks[k].theta;
      EXPECT_EQ(e.tp, e0.tp);
      EXPECT_EQ(e.fn, e0.fn);
      EXPECT_EQ(e.n_labeled, e0.n_labeled);
    }
  }
  // The retrained reading with the same seed does learn from the same kind of trials.
  o.strategy = Strategy::kRandomLegal;
  EXPECT_GT(RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o).final_instances, 5u * 6u);
}

// The paper's pretraining: each pretraining object's recordings carry the labels of one
// drawn query only.
TEST(OnralLoop, QueryPretrainingLabelsOnlyTheQueriedAttributes) {
  for (int n : {1, 2}) {
    LoopOptions o = SmallOptions(Strategy::kRepeatedAssembly, n);
    o.pretraining = LoopOptions::Pretraining::kQuery;
    o.num_batches = 0;
    o.keep_dataset = true;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    ASSERT_EQ(r.final_instances, 5u * 6u);
    for (const auto& object : r.pretraining_objects) {
      std::set<std::size_t> labeled;
      for (const auto& data : r.dataset.behaviors) {
        for (std::size_t i = 0; i < data.num_instances(); ++i) {
          if (data.object[i] != object) continue;
          for (std::size_t a = 0; a < kAttributes.size(); ++a) {
            if (data.labels[a][i] >= 0) labeled.insert(a);
          }
        }
      }
      EXPECT_EQ(labeled.size(), static_cast<std::size_t>(n)) << object;
    }
    EXPECT_GT(r.curve[0].test_accuracy, 0) << "a policy is still built and evaluated";
  }
}

// delta "auto": 1 + the most recordings of one behavior on pretraining and training objects
// (here 12 objects x 3 recordings), whatever delta says.
TEST(OnralLoop, AutoDeltaIsTheLargestLabelableCountPlusOne) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.auto_delta = true;
  o.itrs.delta = 5;
  o.num_batches = 1;
  auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  for (const auto& point : r.curve) {
    EXPECT_EQ(point.delta, 37);
    for (const auto& c : point.observation_checks) EXPECT_LT(c.theta.n_labeled, point.delta);
  }
  o.auto_delta = false;
  r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  EXPECT_EQ(r.curve[0].delta, 5);
}

// Validation runs never meet a test object: not in training, not in evaluation.
TEST(OnralLoop, ValidationNeverReadsTestObjects) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.keep_test_trials = true;
  const auto tested = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  o.evaluate_on_validation = true;
  const auto validated = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  EXPECT_EQ(validated.pretraining_objects, tested.pretraining_objects);
  const std::set<std::string> test(tested.testing_objects.begin(), tested.testing_objects.end());
  std::set<std::string> train_third(tested.training_objects.begin(), tested.training_objects.end());
  EXPECT_EQ(validated.testing_objects.size(), 2u);
  EXPECT_EQ(validated.training_objects.size(), 4u);
  for (const auto& object : validated.testing_objects)
    EXPECT_TRUE(train_third.count(object)) << object;
  for (const auto& object : validated.training_objects)
    EXPECT_TRUE(train_third.count(object)) << object;
  int evaluated = 0;
  for (const auto& t : validated.trials) {
    EXPECT_FALSE(test.count(t.object)) << t.phase << " trial on test object " << t.object;
    evaluated += t.phase == "test";
  }
  EXPECT_EQ(evaluated, 3 * 60);
}

// Bounded shaping leaves no action with a positive reward; the paper's shaping at a large
// alpha has some (the loop), and the calibrated strategy bounds it always.
TEST(OnralLoop, BoundedShapingHasNoPositiveRewardStep) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.itrs = {.alpha = 8, .beta = 0, .delta = 1000};
  o.keep_test_trials = true;
  const auto paper = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  int positive = 0;
  for (const auto& t : paper.trials) positive += t.positive_reward_steps;
  EXPECT_GT(positive, 0);
  EXPECT_GT(paper.curve[0].mean_positive_reward_steps, 0);
  o.bounded_shaping = true;
  for (Strategy s : {Strategy::kItrs, Strategy::kItrsCalibrated}) {
    o.strategy = s;
    o.bounded_shaping = s == Strategy::kItrs;
    const auto bounded = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    for (const auto& t : bounded.trials) EXPECT_EQ(t.positive_reward_steps, 0) << StrategyName(s);
    for (const auto& point : bounded.curve) EXPECT_EQ(point.mean_positive_reward_steps, 0);
  }
}

// The calibration of each batch bins every test trial, by its belief in the answer it reported.
TEST(OnralLoop, CalibrationBinsEveryTestTrial) {
  for (Strategy s : {Strategy::kRandomLegal, Strategy::kItrs, Strategy::kItrsCalibrated}) {
    LoopOptions o = SmallOptions(s, 2);
    o.keep_test_trials = true;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    for (const auto& point : r.curve) {
      std::vector<double> beliefs;
      std::vector<bool> right;
      for (const auto& t : r.trials) {
        if (t.phase != "test" || t.batch != point.batch) continue;
        beliefs.push_back(t.beliefs.back()[t.answer]);
        right.push_back(t.correct);
      }
      ASSERT_EQ(beliefs.size(), 60u);
      const auto bins = CalibrationBins(beliefs, right);
      ASSERT_EQ(point.calibration.size(), bins.size());
      int total = 0;
      for (std::size_t k = 0; k < bins.size(); ++k) {
        EXPECT_EQ(point.calibration[k].count, bins[k].count);
        EXPECT_DOUBLE_EQ(point.calibration[k].accuracy, bins[k].accuracy);
        total += bins[k].count;
      }
      EXPECT_EQ(total, 60);
      EXPECT_DOUBLE_EQ(point.calibration_error, ExpectedCalibrationError(bins));
    }
  }
}

// itrs-calibrated fits its reliability from the training trials it was told the answer of
// (none before the first batch); its prior is uniform unless base rates are asked for.
TEST(OnralLoop, CalibratedStrategyFitsItsReliabilityOnTrainingTrials) {
  LoopOptions o = SmallOptions(Strategy::kItrsCalibrated, 1);
  o.keep_test_trials = true;
  for (bool unseen : {true, false}) {
    o.calibrated.fit_on_unseen_objects = unseen;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    EXPECT_EQ(r.curve[0].reliability, 1);
    for (const auto& point : r.curve) {
      EXPECT_GT(point.reliability, 0);
      EXPECT_LE(point.reliability, 1);
    }
    EXPECT_LT(r.curve.back().reliability, 1) << "its evidence errs together";
    for (const auto& t : r.trials) {
      EXPECT_EQ(t.actions.back().rfind("report_", 0), 0u);
      EXPECT_NEAR(t.beliefs.front()[1], 0.5, 1e-12);
    }
    EXPECT_GT(r.curve.back().test_accuracy, 0.7);
  }
  // Base rates: the prior is the labeled objects' share (add-one), not 1/2.
  o.calibrated.base_rate_prior = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  bool any_not_half = false;
  for (const auto& t : r.trials)
    any_not_half = any_not_half || std::abs(t.beliefs.front()[1] - 0.5) > 1e-6;
  EXPECT_TRUE(any_not_half);
}

// Per attribute, the robot's labeled objects at the end of the run: (negative, positive).
std::map<std::string, std::pair<int, int>> LabeledObjectCounts(const LoopResult& r) {
  std::map<std::string, std::pair<int, int>> counts;
  for (std::size_t a = 0; a < kAttributes.size(); ++a) {
    std::map<std::string, int> label_of;
    for (const auto& data : r.dataset.behaviors) {
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        if (data.labels[a][i] >= 0) label_of[data.object[i]] = data.labels[a][i];
      }
    }
    auto& [negative, positive] = counts[kAttributes[a]];
    for (const auto& [object, label] : label_of) (label ? positive : negative)++;
  }
  return counts;
}

// The fit's trials are first encounters: a training trial enters only if no earlier batch
// queried its object for any of its attributes. N = 2 labels only right answers, so without
// this the objects answered wrong would keep entering the fit.
TEST(OnralLoop, CalibratedFitCountsOnlyFirstEncounters) {
  for (int n : {1, 2}) {
    LoopOptions o = SmallOptions(Strategy::kItrsCalibrated, n);
    o.num_batches = 4;
    const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
    std::set<std::pair<std::string, std::string>> earlier;  // (object, attribute)
    int expected = 0, excluded = 0;
    for (int b = 0; b < o.num_batches; ++b) {
      std::vector<std::pair<std::string, std::string>> batch;
      for (const auto& t : r.trials) {
        if (t.phase != "train" || t.batch != b) continue;
        bool first = true;
        for (const auto& a : t.query) {
          first = first && !earlier.count({t.object, a});
          batch.push_back({t.object, a});
        }
        (first ? expected : excluded)++;
      }
      earlier.insert(batch.begin(), batch.end());
      EXPECT_EQ(r.curve[b + 1].reliability_trials, expected) << "N=" << n << " batch " << b + 1;
    }
    EXPECT_EQ(r.curve[0].reliability_trials, 0);
    EXPECT_GT(excluded, 0) << "N=" << n << ": the rule is only tested when objects recur";
  }
}

// A belief that ties (here: a report worth too little to explore, and no entropy bonus, so
// every trial reports at its uniform prior) is answered with the robot's base rate.
TEST(OnralLoop, CalibratedTieIsAnsweredWithTheBaseRate) {
  LoopOptions o = SmallOptions(Strategy::kItrsCalibrated, 1);
  o.report_reward = 1e-3;
  o.itrs.alpha = 0;
  o.keep_test_trials = true;
  o.keep_dataset = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  std::map<std::string, int> majority;  // -1 on a tie
  for (const auto& [attribute, counts] : LabeledObjectCounts(r)) {
    const auto [negative, positive] = counts;
    majority[attribute] = positive == negative ? -1 : positive > negative;
  }
  std::set<int> answers;
  int checked = 0;
  for (const auto& t : r.trials) {
    if (t.phase != "test" || t.batch != o.num_batches) continue;
    ASSERT_EQ(t.actions.size(), 1u) << "reports at once";
    answers.insert(t.answer);
    if (majority.at(t.query[0]) < 0) continue;
    EXPECT_EQ(t.answer, majority.at(t.query[0])) << t.query[0];
    ++checked;
  }
  EXPECT_GT(checked, 0);
  EXPECT_EQ(answers.size(), 2u) << "the attributes' base rates differ in the small dataset";
}

// The base-rate answer: per query, the most frequent value among the robot's labeled objects
// (ties to 0), scored on the same test trials.
TEST(OnralLoop, BaseRateAccuracyAnswersTheRobotsMajority) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.keep_test_trials = true;
  o.keep_dataset = true;
  const auto r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  std::map<std::string, int> answer;
  for (const auto& [attribute, counts] : LabeledObjectCounts(r))
    answer[attribute] = counts.second > counts.first ? 1 : 0;
  int right = 0, count = 0;
  for (const auto& t : r.trials) {
    if (t.phase != "test" || t.batch != o.num_batches) continue;
    ++count;
    right += t.truth == answer.at(t.query[0]);
  }
  ASSERT_EQ(count, 60);
  EXPECT_DOUBLE_EQ(r.curve.back().base_rate_accuracy, static_cast<double>(right) / count);
}

TEST(OnralLoop, RejectsBadInput) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  EXPECT_THROW(RunOnralLoop(testing::SmallRecordedDataset(), {"heavy", "purple"}, o),
               std::invalid_argument);
  o.costs.erase("push");
  EXPECT_THROW(RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o),
               std::invalid_argument);
  EXPECT_THROW(StrategyFromString("greedy"), std::invalid_argument);
  EXPECT_EQ(StrategyFromString("repeated-assembly"), Strategy::kRepeatedAssembly);
  for (Strategy st : {Strategy::kRandomLegal, Strategy::kRandomLegalOffline,
                      Strategy::kRepeatedAssembly, Strategy::kItrs, Strategy::kItrsCalibrated}) {
    EXPECT_EQ(StrategyFromString(StrategyName(st)), st);
  }
}

// Bad news is said in words: solves stopped before the target gap (counted from the batches)
// and a final accuracy at or below the majority-class rate, in RunWarnings() and run.json.
TEST(OnralLoop, RunWarningsNameUnconvergedSolvesAndAccuracyAtTheMajorityRate) {
  LoopOptions o = SmallOptions(Strategy::kItrs, 1);
  o.solver.max_iterations = 1;  // one trial cannot close a gap of 0
  o.solver.target_gap = 0;
  LoopResult r = RunOnralLoop(testing::SmallRecordedDataset(), kAttributes, o);
  int solves = 0, unconverged = 0, batches = 0;
  for (const auto& p : r.curve) {
    solves += p.num_solves;
    unconverged += p.num_unconverged;
    batches += p.num_unconverged > 0;
  }
  ASSERT_GT(unconverged, 0);
  std::vector<std::string> warnings = RunWarnings(r);
  ASSERT_FALSE(warnings.empty());
  EXPECT_EQ(
      warnings[0].rfind(
          std::to_string(unconverged) + " of " + std::to_string(solves) +
              " solves stopped at the solver's iteration or time limit before its target gap, in " +
              std::to_string(batches) + " of " + std::to_string(r.curve.size()) + " batches",
          0),
      0u)
      << warnings[0];
  const bool at_or_below = r.curve.back().test_accuracy <= r.majority_rate;
  EXPECT_EQ(warnings.size(), at_or_below ? 2u : 1u);
  r.majority_rate = 1.0;  // no accuracy is above it
  warnings = RunWarnings(r);
  ASSERT_EQ(warnings.size(), 2u);
  char accuracy[32];
  std::snprintf(accuracy, sizeof accuracy, "%.4g", r.curve.back().test_accuracy);
  EXPECT_EQ(warnings[1],
            "final test accuracy " + std::string(accuracy) +
                " is not above the majority-class rate 1 (always answering each attribute's most "
                "frequent value); " +
                std::to_string(r.curve.size()) + " of " + std::to_string(r.curve.size()) +
                " batches at or below it");
  const auto run_json = nlohmann::json::parse(FormatRunJson(r, {{"test", true}}));
  EXPECT_EQ(run_json["warnings"], nlohmann::json(warnings));
  // A run with converged solves above the majority rate has none.
  for (auto& p : r.curve) p.num_unconverged = 0;
  r.majority_rate = 0;
  EXPECT_TRUE(RunWarnings(r).empty());
}

}  // namespace
}  // namespace onral::plan
