#include "plan/simulator.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "plan/belief.h"

namespace onral::plan {
namespace {

int Sample(const std::vector<double>& weights, std::mt19937_64& rng) {
  double total = 0;
  for (double w : weights) total += w;
  double u = std::uniform_real_distribution<double>(0, total)(rng);
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (u < weights[i]) return static_cast<int>(i);
    u -= weights[i];
  }
  for (std::size_t i = weights.size(); i-- > 0;) {
    if (weights[i] > 0) return static_cast<int>(i);
  }
  return 0;
}

bool Absorbing(const Pomdp& pomdp, int s) {
  for (int a = 0; a < pomdp.num_actions(); ++a) {
    if (!pomdp.legal(s, a)) continue;
    const auto& row = pomdp.transitions(a, s);
    if (pomdp.reward(s, a) != 0 || row.size() != 1 || row[0].state != s) return false;
  }
  return true;
}

}  // namespace

SimulationResult Simulate(const Pomdp& pomdp, const AlphaVectors& policy,
                          const SimulationOptions& options) {
  if (options.num_trials < 1)
    throw std::invalid_argument("SimulationOptions::num_trials must be >= 1");
  if (policy.num_states != pomdp.num_states()) {
    throw std::invalid_argument("policy has " + std::to_string(policy.num_states) +
                                " states, the model " + std::to_string(pomdp.num_states()));
  }
  for (std::size_t k = 0; k < policy.vectors.size(); ++k) {
    const AlphaVector& vector = policy.vectors[k];
    if (vector.action < 0 || vector.action >= pomdp.num_actions()) {
      throw std::invalid_argument("policy vector " + std::to_string(k) + " has action " +
                                  std::to_string(vector.action) + ", the model " +
                                  std::to_string(pomdp.num_actions()) + " actions");
    }
    if (static_cast<int>(vector.values.size()) != pomdp.num_states()) {
      throw std::invalid_argument("policy vector " + std::to_string(k) + " has " +
                                  std::to_string(vector.values.size()) + " values, the model " +
                                  std::to_string(pomdp.num_states()) + " states");
    }
  }
  std::mt19937_64 rng(options.seed);
  std::vector<char> absorbing(pomdp.num_states());
  for (int s = 0; s < pomdp.num_states(); ++s) absorbing[s] = Absorbing(pomdp, s);
  // The belief's mass outside absorbing states, below which a trial in an absorbing state ends.
  constexpr double kOpenMass = 1e-12;
  auto open_mass = [&](const std::vector<double>& belief) {
    double mass = 0;
    for (int s = 0; s < pomdp.num_states(); ++s) {
      if (!absorbing[s]) mass += belief[s];
    }
    return mass;
  };
  SimulationResult result;
  std::vector<double> weights;
  for (int trial = 0; trial < options.num_trials; ++trial) {
    TrialResult out;
    std::vector<double> belief = pomdp.initial_belief();
    int state = Sample(belief, rng);
    double discount = 1;
    for (int step = 0;
         step < options.max_steps && !(absorbing[state] && open_mass(belief) < kOpenMass); ++step) {
      TraceStep record;
      record.step = step + 1;
      record.state = state;
      record.action = BestAction(policy, belief);
      record.reward = pomdp.reward(state, record.action);
      for (int s = 0; s < pomdp.num_states(); ++s)
        record.expected_reward += belief[s] * pomdp.reward(s, record.action);
      const auto& row = pomdp.transitions(record.action, state);
      weights.clear();
      for (const Transition& t : row) weights.push_back(t.probability);
      int next = row[Sample(weights, rng)].state;
      weights.clear();
      for (int z = 0; z < pomdp.num_observations(); ++z) {
        weights.push_back(pomdp.observation_probability(record.action, next, z));
      }
      record.observation = Sample(weights, rng);
      out.discounted_return += discount * record.reward;
      out.total_reward += record.reward;
      out.expected_return += discount * record.expected_reward;
      discount *= pomdp.discount();
      std::vector<double> next_belief =
          UpdateBelief(pomdp, belief, record.action, record.observation);
      if (trial == 0) {
        record.belief = std::move(belief);
        out.steps.push_back(std::move(record));
      }
      belief = std::move(next_belief);
      state = next;
      ++out.num_steps;
    }
    if (out.num_steps == options.max_steps) ++result.trials_at_step_limit;
    result.trials.push_back(std::move(out));
  }
  // Mean and standard error of the mean in two passes (equal returns give exactly 0).
  const double n = options.num_trials;
  auto estimate = [&](double TrialResult::*field, double* mean, double* error) {
    double sum = 0, squares = 0;
    for (const TrialResult& t : result.trials) sum += t.*field;
    *mean = sum / n;
    for (const TrialResult& t : result.trials) squares += (t.*field - *mean) * (t.*field - *mean);
    *error = n > 1 ? std::sqrt(squares / (n - 1) / n) : 0.0;
  };
  estimate(&TrialResult::discounted_return, &result.mean_discounted_return, &result.standard_error);
  estimate(&TrialResult::expected_return, &result.mean_expected_return,
           &result.expected_standard_error);
  return result;
}

}  // namespace onral::plan
