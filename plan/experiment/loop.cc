// loop.h's free functions: the model, step and feedback rules live sessions share with the loop,
// the strategies' names, LoopOptions::Validate(), and RunOnralLoop() over LoopRunner.
#include "plan/experiment/loop.h"

#include <algorithm>
#include <bit>
#include <limits>
#include <stdexcept>

#include "plan/experiment/loop_runner.h"

namespace onral::plan {

OnralModelOptions QueryModelOptions(const LoopOptions& options, std::vector<std::string> attributes,
                                    const std::vector<std::string>& behaviors) {
  OnralModelOptions model;
  model.attributes = std::move(attributes);
  model.behaviors = behaviors;
  model.costs = options.costs;
  model.discount = options.discount;
  model.failure_probability = options.failure_probability;
  model.report_reward = options.report_reward;
  model.itrs = options.itrs;
  if (!IsShaped(options.strategy)) model.itrs.alpha = model.itrs.beta = 0;
  model.bounded_shaping = options.bounded_shaping;
  return model;
}

void ApplyRunDefaults(LoopOptions* options) {
  const int n = options->attributes_per_query;
  if (options->trials_per_batch == 0) options->trials_per_batch = n == 1 ? 40 : 50;
  if (options->budget_seconds == 0) options->budget_seconds = n == 1 ? 50 : 80;
  if (options->max_trial_seconds == 0) options->max_trial_seconds = 4 * options->budget_seconds;
  options->learn.folds.seed = DeriveSeed(options->seed, 0, 0);
  options->learn.num_threads = options->num_threads;
  if (!IsShaped(options->strategy)) options->itrs.alpha = options->itrs.beta = 0;
  if (options->strategy == Strategy::kItrsCalibrated) options->bounded_shaping = true;
}

LoopStep ChooseLoopStep(const Pomdp& pomdp, const AlphaVectors& policy,
                        const std::vector<double>& belief, int state, int steps, double cost,
                        int max_steps, double max_trial_seconds) {
  LoopStep next;
  int action = -1;
  if (steps < max_steps && cost < max_trial_seconds) {
    double best = -std::numeric_limits<double>::infinity();
    for (const auto& v : policy.vectors) {
      if (!pomdp.legal(state, v.action)) continue;
      double value = 0;
      for (std::size_t s = 0; s < belief.size(); ++s) value += v.values[s] * belief[s];
      if (value > best) best = value, action = v.action;
    }
  }
  // Observations z_<y> for the 2^N values of y, then none; actions the behaviors, then report_<y>.
  const int reports = pomdp.num_observations() - 1;
  const int num_attributes = std::countr_zero(static_cast<unsigned>(reports));
  const int behaviors = pomdp.num_actions() - reports;
  if (action >= 0 && action < behaviors) {
    next.action = action;
  } else if (action >= behaviors) {
    next.answer = action - behaviors;
  } else {
    const auto y = MarginalY(belief, num_attributes);
    next.answer = static_cast<int>(std::max_element(y.begin(), y.end()) - y.begin());
    next.forced = true;
  }
  return next;
}

int LoopSuccessorState(const Pomdp& pomdp, int action, int state) {
  const auto& row = pomdp.transitions(action, state);
  return std::max_element(
             row.begin(), row.end(),
             [](const Transition& a, const Transition& b) { return a.probability < b.probability; })
      ->state;
}

std::vector<double> MarginalY(const std::vector<double>& belief, int num_attributes) {
  const int Y = 1 << num_attributes;
  std::vector<double> y(Y, 0.0);
  for (int s = 0; s + 1 < static_cast<int>(belief.size()); ++s) y[s % Y] += belief[s];
  return y;
}

std::vector<std::int8_t> FeedbackLabels(const std::vector<int>& query, int truth, bool correct,
                                        std::size_t num_slots, bool always_learn) {
  std::vector<std::int8_t> labels(num_slots, -1);
  if (query.size() == 1 || correct || always_learn) {
    for (std::size_t i = 0; i < query.size(); ++i) labels[query[i]] = (truth >> i) & 1;
  }
  return labels;
}

Strategy StrategyFromString(const std::string& name) {
  for (Strategy s : {Strategy::kRandomLegal, Strategy::kRandomLegalOffline,
                     Strategy::kRepeatedAssembly, Strategy::kItrs, Strategy::kItrsCalibrated}) {
    if (name == StrategyName(s)) return s;
  }
  throw std::invalid_argument(
      "unknown strategy '" + name +
      "': expected random-legal, random-legal-offline, repeated-assembly, itrs or itrs-calibrated");
}

std::string StrategyName(Strategy strategy) {
  switch (strategy) {
    case Strategy::kRandomLegal:
      return "random-legal";
    case Strategy::kRandomLegalOffline:
      return "random-legal-offline";
    case Strategy::kRepeatedAssembly:
      return "repeated-assembly";
    case Strategy::kItrs:
      return "itrs";
    case Strategy::kItrsCalibrated:
      return "itrs-calibrated";
  }
  return "?";
}

void LoopOptions::Validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("LoopOptions::" + what); };
  if (attributes_per_query < 1 || attributes_per_query > 4)
    fail("attributes_per_query must be in 1..4");
  if (num_batches < 0) fail("num_batches must be >= 0");
  if (trials_per_batch < 0) fail("trials_per_batch must be >= 0");
  if (num_test_trials < 0) fail("num_test_trials must be >= 0");
  if (budget_seconds < 0) fail("budget_seconds must be >= 0");
  if (max_steps < 1) fail("max_steps must be >= 1");
  if (!(failure_probability >= 0 && failure_probability < 1))
    fail("failure_probability must be in [0, 1)");
  if (num_threads < 1) fail("num_threads must be >= 1");
  solver.Validate();
}

LoopResult RunOnralLoop(const learn::Dataset& recorded, const std::vector<std::string>& attributes,
                        const LoopOptions& options, const LoopCallback& callback) {
  internal::LoopRunner runner(recorded, attributes, options);
  return runner.Run(callback);
}

}  // namespace onral::plan
