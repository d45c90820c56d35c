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
  std::vector<double> belief;  // before the action
};

struct TrialResult {
  std::vector<TraceStep> steps;
  double discounted_return = 0;
  double total_reward = 0;
};

struct SimulationResult {
  std::vector<TrialResult> trials;  // only the first trial keeps its steps
  double mean_discounted_return = 0;
  double standard_error = 0;  // of the mean
};

/// Runs the greedy policy of `policy` from the initial belief: states and observations sampled
/// from the model with a std::mt19937_64 seeded by options.seed (same seed => same trials).
SimulationResult Simulate(const Pomdp& pomdp, const AlphaVectors& policy, const SimulationOptions& options);

}  // namespace onral::plan
