#pragma once

#include <string>
#include <vector>

namespace onral::plan {

/// One nonzero entry of a row of T(s, a, .).
struct Transition {
  int state = 0;
  double probability = 0;
};

/// The plain data of a discrete POMDP (Cassandra semantics: O depends on the action and the
/// end state). Fill it, then construct a Pomdp, which checks it.
struct PomdpSpec {
  std::vector<std::string> states, actions, observations;
  double discount = 0.95;
  /// transitions[a][s]: the nonzero entries of T(s, a, .), any order, no duplicates.
  std::vector<std::vector<std::vector<Transition>>> transitions;
  /// observation_probabilities[a][s' * |Z| + z] = O(z | a, s').
  std::vector<std::vector<double>> observation_probabilities;
  /// rewards[a][s] = R(s, a), the expected immediate reward.
  std::vector<std::vector<double>> rewards;
  std::vector<double> initial_belief;
  /// legal[s][a] != 0 when a may be chosen in s. Empty: every action is legal everywhere.
  /// Files cannot hold it; a model with illegal actions should also make them unattractive.
  std::vector<std::vector<char>> legal;
};

/// A checked POMDP. Rows of T and O and the initial belief sum to 1 within `kTolerance`.
class Pomdp {
 public:
  static constexpr double kTolerance = 1e-6;
  /// The largest |R(s, a)|: keeps R / (1 - discount), and the solver's sums of such values,
  /// far from overflow for any discount below 1 (1 / (1 - discount) < 1e16 in doubles).
  static constexpr double kMaxRewardMagnitude = 1e100;
  /// @throws std::invalid_argument naming the action, state and sum of a bad row, or the
  /// field of any other inconsistency (sizes, probabilities outside [0, 1], discount, a
  /// reward that is not finite or exceeds kMaxRewardMagnitude, a name given twice).
  explicit Pomdp(PomdpSpec spec);

  int num_states() const { return static_cast<int>(spec_.states.size()); }
  int num_actions() const { return static_cast<int>(spec_.actions.size()); }
  int num_observations() const { return static_cast<int>(spec_.observations.size()); }
  double discount() const { return spec_.discount; }
  const std::string& state_name(int s) const { return spec_.states[s]; }
  const std::string& action_name(int a) const { return spec_.actions[a]; }
  const std::string& observation_name(int z) const { return spec_.observations[z]; }
  const std::vector<std::string>& state_names() const { return spec_.states; }
  const std::vector<std::string>& action_names() const { return spec_.actions; }
  const std::vector<std::string>& observation_names() const { return spec_.observations; }

  const std::vector<Transition>& transitions(int a, int s) const { return spec_.transitions[a][s]; }
  double observation_probability(int a, int next_state, int z) const {
    return spec_.observation_probabilities[a][next_state * num_observations() + z];
  }
  double reward(int s, int a) const { return spec_.rewards[a][s]; }
  const std::vector<double>& initial_belief() const { return spec_.initial_belief; }
  bool legal(int s, int a) const { return spec_.legal.empty() || spec_.legal[s][a] != 0; }
  bool has_legality_mask() const { return !spec_.legal.empty(); }
  const PomdpSpec& spec() const { return spec_; }

  /// Index of a name, or -1.
  int FindState(const std::string& name) const;
  int FindAction(const std::string& name) const;
  int FindObservation(const std::string& name) const;

 private:
  PomdpSpec spec_;
};

}  // namespace onral::plan
