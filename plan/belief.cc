#include "plan/belief.h"

#include <stdexcept>
#include <string>

namespace onral::plan {
namespace {

std::vector<double> Unnormalized(const Pomdp& pomdp, const std::vector<double>& belief, int action,
                                 int observation) {
  if (static_cast<int>(belief.size()) != pomdp.num_states()) {
    throw std::invalid_argument("belief has " + std::to_string(belief.size()) +
                                " entries, the model " + std::to_string(pomdp.num_states()) +
                                " states");
  }
  if (action < 0 || action >= pomdp.num_actions() || observation < 0 ||
      observation >= pomdp.num_observations()) {
    throw std::invalid_argument("action or observation index out of range");
  }
  std::vector<double> next(pomdp.num_states(), 0.0);
  for (int s = 0; s < pomdp.num_states(); ++s) {
    if (belief[s] == 0) continue;
    for (const Transition& t : pomdp.transitions(action, s)) {
      next[t.state] +=
          belief[s] * t.probability * pomdp.observation_probability(action, t.state, observation);
    }
  }
  return next;
}

}  // namespace

double ObservationProbability(const Pomdp& pomdp, const std::vector<double>& belief, int action,
                              int observation) {
  double sum = 0;
  for (double p : Unnormalized(pomdp, belief, action, observation)) sum += p;
  return sum;
}

std::vector<double> UpdateBelief(const Pomdp& pomdp, const std::vector<double>& belief, int action,
                                 int observation) {
  std::vector<double> next = Unnormalized(pomdp, belief, action, observation);
  double sum = 0;
  for (double p : next) sum += p;
  if (!(sum > 0)) {
    throw std::invalid_argument("observation '" + pomdp.observation_name(observation) +
                                "' is impossible after action '" + pomdp.action_name(action) +
                                "' from this belief (probability 0)");
  }
  for (double& p : next) p /= sum;
  return next;
}

}  // namespace onral::plan
