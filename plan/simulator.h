#pragma once

#include <cstdint>
#include <vector>

#include "plan/alpha_vectors.h"
#include "plan/pomdp.h"

namespace onral::plan {

struct SimulationOptions {
  int num_trials = 1;
  int max_steps = 500;  // a trial also ends in an absorbing zero-reward state (On-RAL's term)
  std::uint64_t seed = 1;
};

/// One step of a trace (paper Table III): the action taken from `belief`, the observation
/// received and the reward.
struct TraceStep {
  int step = 0;
  int state = 0;  // the true state before the action
  int action = 0;
  int observation = 0;
  double reward = 0;
  double expected_reward = 0;  // sum_s b(s) R(s, a): the reward's expectation given the history
  std::vector<double> belief;  // before the action
};

struct TrialResult {
  std::vector<TraceStep> steps;
  double discounted_return = 0;
  double total_reward = 0;
  /// sum_t gamma^t sum_s b_t(s) R(s, a_t) along the same trial: each reward replaced by its
  /// expectation given the actions and observations so far (b_t is exactly P(s_t | history)).
  double expected_return = 0;
  int num_steps = 0;
};

struct SimulationResult {
  std::vector<TrialResult> trials;  // only the first trial keeps its steps
  double mean_discounted_return = 0;
  double standard_error = 0;  // of the mean
  /// The mean of the trials' expected_return and its standard error: an estimate of the same
  /// value (the policy's expected discounted return from b0), unbiased by the tower property,
  /// without the variance of the hidden state's rewards. For On-RAL the final report's +-300
  /// becomes 300 (2 b(y) - 1): about a quarter of the standard error at N=5 (docs/plan.md).
  double mean_expected_return = 0;
  double expected_standard_error = 0;
  /// Trials that ran into options.max_steps: a policy that does not stop (a report it cannot
  /// make, or a loop the model rewards) shows here first.
  int trials_at_step_limit = 0;
};

/// Runs the greedy policy of `policy` from the initial belief: states and observations sampled
/// from the model with a std::mt19937_64 seeded by options.seed (same seed => same trials). A
/// trial ends after options.max_steps, or once the true state is absorbing (zero reward, stays
/// put) and the belief has less than 1e-12 of its mass outside absorbing states (so that
/// the expected rewards stop where the history says the trial is over: for On-RAL, at the
/// report).
/// @throws std::invalid_argument if options.num_trials < 1, or a vector of `policy` has an
/// action outside the model or a length other than its number of states.
SimulationResult Simulate(const Pomdp& pomdp, const AlphaVectors& policy,
                          const SimulationOptions& options);

}  // namespace onral::plan
