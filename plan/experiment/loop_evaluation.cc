// The loop's evaluation after pretraining and each batch: test trials that add no data, and
// what the curve point reports of them.
#include <algorithm>
#include <limits>

#include "plan/experiment/loop_runner.h"

namespace onral::plan::internal {
namespace {

// The accuracy of always answering, per query, the most frequent true y among the test trials.
double MajorityRate(const std::vector<TrialDraw>& draws, const std::vector<TrialLog>& logs) {
  std::map<std::vector<int>, std::map<int, int>> truth_counts;
  for (std::size_t t = 0; t < logs.size(); ++t) ++truth_counts[draws[t].query][logs[t].truth];
  int majority = 0;
  for (const auto& [query, counts] : truth_counts) {
    int best = 0;
    for (const auto& [y, c] : counts) best = std::max(best, c);
    majority += best;
  }
  return !logs.empty() ? static_cast<double>(majority) / logs.size() : 0;
}

}  // namespace

void LoopRunner::Evaluate(int batch, CurvePoint* point, LoopResult* result) {
  const int count = options_.num_test_trials;
  std::vector<TrialDraw> draws(count);
  std::vector<std::uint64_t> seeds(count);
  for (int t = 0; t < count; ++t) {
    // Common random numbers: the same test objects and queries after every batch.
    std::mt19937_64 rng(DeriveSeed(options_.seed, kTestStream, t));
    draws[t] = DrawQuery(testing_objects_, &rng);
    seeds[t] = DeriveSeed(options_.seed, kTestStream + 16 * (batch + 1), t);
  }
  point->num_solves = PreparePolicies(draws, &point->solve_seconds, point);
  auto start = Clock::now();
  std::vector<TrialLog> logs = RunTrials(draws, seeds, nullptr);
  point->trial_seconds += SecondsSince(start);
  ScoreAnswers(draws, logs, point);
  point->base_rate_accuracy = BaseRateAccuracy(draws, logs);
  point->delta = options_.itrs.delta;
  point->reliability = reliability_;
  point->reliability_trials = static_cast<int>(labeled_trials_.size());
  point->observation_checks = ObservationChecks(draws, logs);
  result->majority_rate = MajorityRate(draws, logs);
  if (options_.keep_test_trials) {
    for (int t = 0; t < count; ++t) {
      logs[t].phase = "test";
      logs[t].batch = batch;
      logs[t].index = t;
      result->trials.push_back(std::move(logs[t]));
    }
  }
}

// Accuracy (overall and per queried attribute), mean cost, calibration of the belief in the
// answer and the shaping's positive steps of the test trials.
void LoopRunner::ScoreAnswers(const std::vector<TrialDraw>& draws,
                              const std::vector<TrialLog>& logs, CurvePoint* point) const {
  const int count = static_cast<int>(logs.size());
  std::vector<int> right(attributes_.size(), 0), asked(attributes_.size(), 0);
  int correct = 0;
  double cost = 0;
  std::vector<double> answer_beliefs;
  std::vector<bool> answers_right;
  for (int t = 0; t < count; ++t) {
    answer_beliefs.push_back(std::clamp(logs[t].beliefs.back()[logs[t].answer], 0.0, 1.0));
    answers_right.push_back(logs[t].correct);
    point->mean_answer_belief += answer_beliefs.back() / count;
    point->mean_positive_reward_steps += static_cast<double>(logs[t].positive_reward_steps) / count;
    correct += logs[t].correct;
    cost += logs[t].cost;
    for (int i = 0; i < n_; ++i) {
      ++asked[draws[t].query[i]];
      right[draws[t].query[i]] += logs[t].correct;
    }
  }
  point->calibration = CalibrationBins(answer_beliefs, answers_right);
  point->calibration_error = ExpectedCalibrationError(point->calibration);
  point->test_accuracy = count > 0 ? static_cast<double>(correct) / count : 0;
  point->mean_test_cost = count > 0 ? cost / count : 0;
  for (std::size_t a = 0; a < attributes_.size(); ++a) {
    point->attribute_accuracy.push_back(asked[a] > 0 ? static_cast<double>(right[a]) / asked[a]
                                                     : std::numeric_limits<double>::quiet_NaN());
  }
}

// The accuracy of answering, per query, the most frequent y among the robot's labeled objects.
double LoopRunner::BaseRateAccuracy(const std::vector<TrialDraw>& draws,
                                    const std::vector<TrialLog>& logs) const {
  std::map<std::vector<int>, int> base_rate_answer;  // per query: the robot's most frequent y
  int base_rate_right = 0;
  for (std::size_t t = 0; t < logs.size(); ++t) {
    auto it = base_rate_answer.find(draws[t].query);
    if (it == base_rate_answer.end()) {
      const auto rates = BaseRates(object_labels_, draws[t].query);
      it =
          base_rate_answer
              .emplace(draws[t].query, std::max_element(rates.begin(), rates.end()) - rates.begin())
              .first;
    }
    base_rate_right += logs[t].truth == it->second;
  }
  return !logs.empty() ? static_cast<double>(base_rate_right) / logs.size() : 0;
}

// Theta of each (attribute, behavior) beside the confusion counts of the test trials'
// successful actions (truth x observation, once per queried attribute).
std::vector<CurvePoint::ObservationCheck> LoopRunner::ObservationChecks(
    const std::vector<TrialDraw>& draws, const std::vector<TrialLog>& logs) const {
  std::vector<CurvePoint::ObservationCheck> checks;
  std::map<std::pair<int, std::string>, std::size_t> check_index;
  for (std::size_t a = 0; a < attributes_.size(); ++a) {
    for (const auto& behavior : behaviors_) {
      const auto* entry = theta_.Find(attributes_[a], behavior);
      if (entry == nullptr) continue;
      check_index[{static_cast<int>(a), behavior}] = checks.size();
      checks.push_back({*entry});
    }
  }
  for (std::size_t t = 0; t < logs.size(); ++t) {
    const TrialLog& log = logs[t];
    for (std::size_t k = 0; k < log.observations.size(); ++k) {
      if (log.recorded_trials[k] < 0) continue;
      const std::string& z = log.observations[k];  // z_<bits>, bit i at position 2 + i
      for (int i = 0; i < n_; ++i) {
        auto it = check_index.find({draws[t].query[i], log.actions[k]});
        if (it == check_index.end()) continue;
        auto& c = checks[it->second];
        const bool zi = z[2 + i] == '1', yi = (log.truth >> i) & 1;
        (yi ? (zi ? c.test_tp : c.test_fn) : (zi ? c.test_fp : c.test_tn))++;
      }
    }
  }
  return checks;
}

}  // namespace onral::plan::internal
