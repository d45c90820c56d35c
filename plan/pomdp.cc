#include "plan/pomdp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_set>

#include "common/atomic_file.h"
#include "common/format.h"

namespace onral::plan {
namespace {

[[noreturn]] void Fail(const std::string& message) {
  throw std::invalid_argument("POMDP: " + message);
}

void CheckSize(std::size_t got, std::size_t expected, const std::string& what) {
  if (got != expected) {
    Fail(what + " has " + std::to_string(got) + " entries, expected " + std::to_string(expected));
  }
}

void CheckProbability(double p, const std::string& what) {
  if (!(p >= -Pomdp::kTolerance && p <= 1 + Pomdp::kTolerance)) {
    Fail(what + " = " + FormatDouble(p) + " is not a probability");
  }
}

void CheckSum(double sum, const std::string& what) {
  if (std::abs(sum - 1) > Pomdp::kTolerance)
    Fail(what + " sums to " + FormatDouble(sum) + ", not 1");
}

void CheckUnique(const std::vector<std::string>& names, const std::string& what) {
  std::unordered_set<std::string> seen;
  for (const std::string& name : names) {
    if (!seen.insert(name).second) Fail(what + " '" + name + "' is given twice");
  }
}

int Find(const std::vector<std::string>& names, const std::string& name) {
  auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

}  // namespace

Pomdp::Pomdp(PomdpSpec spec) : spec_(std::move(spec)) {
  const std::size_t S = spec_.states.size(), A = spec_.actions.size(),
                    Z = spec_.observations.size();
  if (S == 0 || A == 0 || Z == 0) Fail("needs at least one state, action and observation");
  if (!(spec_.discount > 0 && spec_.discount <= 1)) {
    Fail("discount = " + FormatDouble(spec_.discount) + " is not in (0, 1]");
  }
  CheckUnique(spec_.states, "state");
  CheckUnique(spec_.actions, "action");
  CheckUnique(spec_.observations, "observation");
  CheckSize(spec_.transitions.size(), A, "transitions");
  CheckSize(spec_.observation_probabilities.size(), A, "observation_probabilities");
  CheckSize(spec_.rewards.size(), A, "rewards");
  CheckSize(spec_.initial_belief.size(), S, "initial_belief");
  for (std::size_t a = 0; a < A; ++a) {
    const std::string& an = spec_.actions[a];
    CheckSize(spec_.transitions[a].size(), S, "transitions of action " + an);
    CheckSize(spec_.observation_probabilities[a].size(), S * Z,
              "observation_probabilities of action " + an);
    CheckSize(spec_.rewards[a].size(), S, "rewards of action " + an);
    for (std::size_t s = 0; s < S; ++s) {
      const std::string row = "T(action " + an + ", state " + spec_.states[s] + ", .)";
      double sum = 0;
      std::vector<char> seen(S, 0);
      for (const Transition& t : spec_.transitions[a][s]) {
        if (t.state < 0 || t.state >= static_cast<int>(S))
          Fail(row + " names a state out of range");
        if (seen[t.state]++) Fail(row + " lists state " + spec_.states[t.state] + " twice");
        CheckProbability(t.probability, row);
        sum += t.probability;
      }
      CheckSum(sum, row);
      const std::string orow = "O(action " + an + ", state " + spec_.states[s] + ", .)";
      sum = 0;
      for (std::size_t z = 0; z < Z; ++z) {
        double p = spec_.observation_probabilities[a][s * Z + z];
        CheckProbability(p, orow);
        sum += p;
      }
      CheckSum(sum, orow);
      const double r = spec_.rewards[a][s];
      if (!std::isfinite(r)) Fail("R(" + spec_.states[s] + ", " + an + ") is not finite");
      if (std::abs(r) > kMaxRewardMagnitude) {
        Fail("R(" + spec_.states[s] + ", " + an + ") = " + FormatDouble(r) + " exceeds " +
             FormatDouble(kMaxRewardMagnitude) + " in magnitude");
      }
    }
  }
  double sum = 0;
  for (double p : spec_.initial_belief) {
    CheckProbability(p, "initial belief");
    sum += p;
  }
  CheckSum(sum, "initial belief");
  if (!spec_.legal.empty()) {
    CheckSize(spec_.legal.size(), S, "legal");
    for (std::size_t s = 0; s < S; ++s) {
      CheckSize(spec_.legal[s].size(), A, "legal of state " + spec_.states[s]);
      if (std::none_of(spec_.legal[s].begin(), spec_.legal[s].end(),
                       [](char c) { return c != 0; })) {
        Fail("state " + spec_.states[s] + " has no legal action");
      }
    }
  }
}

int Pomdp::FindState(const std::string& name) const { return Find(spec_.states, name); }
int Pomdp::FindAction(const std::string& name) const { return Find(spec_.actions, name); }
int Pomdp::FindObservation(const std::string& name) const { return Find(spec_.observations, name); }

}  // namespace onral::plan
