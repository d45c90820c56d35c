// The loop's simulated trials: queries drawn, their policies prepared, one action per step.
#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "plan/belief.h"
#include "plan/experiment/loop_runner.h"
#include "plan/onral_model.h"
#include "plan/solver.h"

namespace onral::plan::internal {
namespace {

std::string Bits(int y, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += ((y >> i) & 1) ? '1' : '0';
  return s;
}

}  // namespace

double LoopRunner::Cost(std::size_t behavior) const { return costs_[behavior]; }

TrialDraw LoopRunner::DrawQuery(const std::vector<std::string>& objects,
                                std::mt19937_64* rng) const {
  TrialDraw d;
  d.object = objects[std::uniform_int_distribution<std::size_t>(0, objects.size() - 1)(*rng)];
  d.query = DrawAttributes(d.object, rng);
  return d;
}

// N of the object's labeled attributes (slots, ascending), drawn without replacement.
std::vector<int> LoopRunner::DrawAttributes(const std::string& object, std::mt19937_64* rng) const {
  const auto& truth = library_.truth.at(object);
  std::vector<int> slots;
  for (std::size_t a = 0; a < attributes_.size(); ++a) {
    if (truth[recorded_attribute_[a]] >= 0) slots.push_back(static_cast<int>(a));
  }
  ONRAL_CHECK(static_cast<int>(slots.size()) >= n_);
  for (int i = 0; i < n_; ++i) {
    std::uniform_int_distribution<std::size_t> pick(i, slots.size() - 1);
    std::swap(slots[i], slots[pick(*rng)]);
  }
  std::vector<int> query(slots.begin(), slots.begin() + n_);
  std::sort(query.begin(), query.end());
  return query;
}

std::vector<double> LoopRunner::MarginalY(const std::vector<double>& belief) const {
  return plan::MarginalY(belief, n_);
}

// Builds (and for POMDP strategies solves) the policies of the drawn queries not cached yet;
// returns how many.
int LoopRunner::PreparePolicies(const std::vector<TrialDraw>& draws, double* seconds,
                                CurvePoint* point) {
  std::vector<std::vector<int>> missing;
  for (const auto& d : draws) {
    if (!policies_.count(d.query) &&
        std::find(missing.begin(), missing.end(), d.query) == missing.end()) {
      missing.push_back(d.query);
    }
  }
  std::sort(missing.begin(), missing.end());
  auto start = Clock::now();
  std::vector<QueryPolicy> built(missing.size());
  std::vector<SolverResult> solved(missing.size());
  ParallelFor(static_cast<int>(missing.size()), options_.num_threads, [&](int k) {
    std::vector<std::string> names;
    for (int a : missing[k]) names.push_back(attributes_[a]);
    OnralModelOptions model = QueryModelOptions(options_, std::move(names), behaviors_);
    if (options_.strategy == Strategy::kItrsCalibrated) model.prior = Prior(missing[k]);
    built[k].pomdp = std::make_unique<Pomdp>(BuildOnralModel(theta_, model));
    if (!IsRandom(options_.strategy)) {
      solved[k] = SolvePomdp(*built[k].pomdp, options_.solver);
      built[k].policy = std::move(solved[k].policy);
    }
  });
  if (point != nullptr && !IsRandom(options_.strategy) && !missing.empty()) {
    for (const auto& r : solved) {
      point->mean_lower_bound += r.lower_bound / missing.size();
      point->mean_upper_bound += r.upper_bound / missing.size();
      point->num_unconverged += r.termination != Termination::kConverged;
    }
  }
  for (std::size_t k = 0; k < missing.size(); ++k) policies_[missing[k]] = std::move(built[k]);
  *seconds += SecondsSince(start);
  return static_cast<int>(missing.size());
}

// Runs trial t of `draws` with the random stream seeds[t], in parallel; `collected` (if any)
// receives what each sensed. Their actions count into steps_.
std::vector<TrialLog> LoopRunner::RunTrials(const std::vector<TrialDraw>& draws,
                                            const std::vector<std::uint64_t>& seeds,
                                            std::vector<std::vector<Collected>>* collected) {
  const int count = static_cast<int>(draws.size());
  std::vector<TrialLog> logs(count);
  std::vector<long> steps(count, 0);
  ParallelFor(count, options_.num_threads, [&](int t) {
    std::mt19937_64 rng(seeds[t]);
    logs[t] = RunTrial(draws[t], &rng, collected ? &(*collected)[t] : nullptr, &steps[t]);
  });
  for (long s : steps) steps_ += s;
  return logs;
}

// One trial under the current models and policies; `collected` receives what it sensed.
TrialLog LoopRunner::RunTrial(const TrialDraw& draw, std::mt19937_64* rng,
                              std::vector<Collected>* collected, long* steps) const {
  const QueryPolicy& qp = policies_.at(draw.query);
  TrialProgress trial;
  trial.log = StartTrial(draw);
  trial.state = trial.log.truth;  // x0
  trial.belief = qp.pomdp->initial_belief();
  for (int step = 0;; ++step) {
    trial.log.beliefs.push_back(MarginalY(trial.belief));
    const LoopStep next = NextStep(qp, draw.query, trial, step, rng);
    if (next.action < 0) {
      trial.log.answer = next.answer;
      trial.log.forced = next.forced;
      trial.log.actions.push_back("report_" + Bits(next.answer, n_));
      break;
    }
    ++*steps;
    Perform(draw, *qp.pomdp, next.action, rng, &trial, collected);
  }
  trial.log.correct = trial.log.answer == trial.log.truth;
  return std::move(trial.log);
}

// The log of a trial before its first action: the object, the query and its true y.
TrialLog LoopRunner::StartTrial(const TrialDraw& draw) const {
  const auto& truth = library_.truth.at(draw.object);
  TrialLog log;
  log.object = draw.object;
  for (int i = 0; i < n_; ++i) {
    log.query.push_back(attributes_[draw.query[i]]);
    if (truth[recorded_attribute_[draw.query[i]]] == 1) log.truth |= 1 << i;
  }
  return log;
}

// The strategy's step: the policy's (ChooseLoopStep()), or for the random strategies a random
// legal behavior within the budget, else the report of the most likely y. kItrsCalibrated
// answers a tie of the belief with the robot's base rates.
LoopStep LoopRunner::NextStep(const QueryPolicy& qp, const std::vector<int>& query,
                              const TrialProgress& trial, int step, std::mt19937_64* rng) const {
  if (!IsRandom(options_.strategy)) {
    LoopStep next = ChooseLoopStep(*qp.pomdp, qp.policy, trial.belief, trial.state, step,
                                   trial.log.cost, options_.max_steps, options_.max_trial_seconds);
    if (next.action < 0 && options_.strategy == Strategy::kItrsCalibrated) {
      next.answer = BreakTie(MarginalY(trial.belief), next.answer,
                             [&] { return BaseRates(object_labels_, query); });
    }
    return next;
  }
  LoopStep next;
  next.action = RandomLegalAction(*qp.pomdp, trial.state, trial.log.cost, options_.budget_seconds,
                                  costs_, rng);
  if (next.action < 0) {
    const auto y = MarginalY(trial.belief);
    next.answer = static_cast<int>(std::max_element(y.begin(), y.end()) - y.begin());
    next.forced = true;
  }
  return next;
}

// Performs `action`: it fails (observes none) or moves x and senses a recorded trial, whose
// observation updates the belief.
void LoopRunner::Perform(const TrialDraw& draw, const Pomdp& pomdp, int action,
                         std::mt19937_64* rng, TrialProgress* trial,
                         std::vector<Collected>* collected) const {
  TrialLog& log = trial->log;
  log.positive_reward_steps += pomdp.reward(trial->state, action) > 0;
  log.actions.push_back(behaviors_[action]);
  log.cost += Cost(action);
  int observation = 1 << n_;  // none
  long instance = -1;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  if (unit(*rng) >= options_.failure_probability) {
    // Success: the most likely transition is the behavior's effect on x.
    trial->state = LoopSuccessorState(pomdp, action, trial->state);
    const DrawnTrial drawn = DrawTrial(library_, recorded_behavior_[action], draw.object, rng);
    if (drawn.instance >= 0) {
      observation = Observe(draw.query, action, drawn);
      instance = drawn.instance;
      if (collected)
        collected->push_back({recorded_behavior_[action], static_cast<std::size_t>(instance)});
    }
  }
  log.recorded_trials.push_back(instance);
  log.observations.push_back(pomdp.observation_name(observation));
  // P(z | b, a) > 0 always with smoothed Theta; keep the belief rather than divide by 0.
  if (ObservationProbability(pomdp, trial->belief, action, observation) > 0) {
    trial->belief = UpdateBelief(pomdp, trial->belief, action, observation);
  }
}

// z of a sensed recorded trial: bit i is the current classifier's prediction of query[i].
int LoopRunner::Observe(const std::vector<int>& query, int action, const DrawnTrial& drawn) const {
  int observation = 0;
  for (int i = 0; i < n_; ++i) {
    const learn::FusedClassifier* classifier = classifiers_[query[i]][action];
    ONRAL_CHECK(classifier != nullptr);
    if (predictions_.Predict(query[i], recorded_behavior_[action], drawn, *classifier))
      observation |= 1 << i;
  }
  return observation;
}

}  // namespace onral::plan::internal
