#include "plan/simulator.h"

#include <gtest/gtest.h>

#include <cmath>

#include "onral_test_model.h"
#include "plan/alpha_vectors.h"
#include "plan/cassandra_format.h"
#include "plan/onral_model.h"
#include "plan/solver.h"
#include "tiger.h"

namespace onral::plan {
namespace {

// A policy of one vector: always `action`.
AlphaVectors Always(const Pomdp& p, int action) {
  AlphaVectors policy;
  policy.num_states = p.num_states();
  policy.vectors.push_back({action, std::vector<double>(p.num_states(), 0.0)});
  return policy;
}

// The two estimates of one value agree within 4 standard errors of their difference (at most
// the sum of the two errors, the trials being the same).
void ExpectSameValue(const SimulationResult& s) {
  EXPECT_NEAR(s.mean_expected_return, s.mean_discounted_return,
              4 * (s.standard_error + s.expected_standard_error));
}

TEST(Simulator, RejectsAPolicyOutsideTheModel) {
  const Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SimulationOptions options;
  auto error_of = [&](const AlphaVectors& policy) {
    try {
      Simulate(tiger, policy, options);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of(Always(tiger, 0)), "no error");
  EXPECT_EQ(error_of(Always(tiger, 3)), "policy vector 0 has action 3, the model 3 actions");
  EXPECT_EQ(error_of(Always(tiger, -1)), "policy vector 0 has action -1, the model 3 actions");
  AlphaVectors short_vector = Always(tiger, 0);
  short_vector.vectors.push_back({1, {0.0}});
  EXPECT_EQ(error_of(short_vector), "policy vector 1 has 1 values, the model 2 states");
}

TEST(Simulator, ExpectedReturnOfAnOnralPolicyIsTheSameValueWithLessNoise) {
  OnralModelOptions o;
  o.attributes = {"red", "empty"};
  o.costs = Cy101Costs();
  const Pomdp p = BuildOnralModel(
      UniformTheta(o.attributes, {"look", "grasp", "lift", "shake", "drop", "push"}, 0.8), o);
  SolverOptions options;
  options.target_gap = 1e-3;
  const SolverResult r = SolvePomdp(p, options);
  ASSERT_EQ(r.termination, Termination::kConverged);
  SimulationOptions sim;
  sim.num_trials = 4000;
  sim.seed = 21;
  const SimulationResult s = Simulate(p, r.policy, sim);
  ExpectSameValue(s);
  // The report's +-300 is what the expectation takes out.
  EXPECT_LT(s.expected_standard_error, 0.5 * s.standard_error);
  EXPECT_GT(s.expected_standard_error, 0);
  EXPECT_GE(s.mean_expected_return, r.lower_bound - 4 * s.expected_standard_error);
  EXPECT_LE(s.mean_expected_return, r.upper_bound + 4 * s.expected_standard_error);
  // The trace's expected rewards are those of the beliefs before each action.
  for (const TraceStep& step : s.trials[0].steps) {
    double expected = 0;
    for (int st = 0; st < p.num_states(); ++st)
      expected += step.belief[st] * p.reward(st, step.action);
    EXPECT_DOUBLE_EQ(step.expected_reward, expected);
  }
  EXPECT_EQ(Simulate(p, r.policy, sim).mean_expected_return, s.mean_expected_return);  // same seed
  // Every trial reports before the step limit; the first keeps all its steps.
  EXPECT_EQ(s.trials_at_step_limit, 0);
  EXPECT_EQ(s.trials[0].num_steps, static_cast<int>(s.trials[0].steps.size()));
}

TEST(Simulator, ExpectedReturnOnTigerWithoutAbsorbingStates) {
  const Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SolverOptions options;
  options.target_gap = 1e-3;
  const SolverResult r = SolvePomdp(tiger, options);
  SimulationOptions sim;
  sim.num_trials = 4000;
  sim.max_steps = 60;
  sim.seed = 5;
  const SimulationResult s = Simulate(tiger, r.policy, sim);
  ExpectSameValue(s);
  EXPECT_LT(s.expected_standard_error, s.standard_error);
  // Listening forever: the same -1 at every step, so the expectation is exact.
  sim.num_trials = 3;
  sim.max_steps = 40;
  const SimulationResult listen = Simulate(tiger, Always(tiger, tiger.FindAction("listen")), sim);
  const double value = -(1 - std::pow(0.95, 40)) / (1 - 0.95);
  EXPECT_NEAR(listen.mean_expected_return, value, 1e-9);
  EXPECT_NEAR(listen.mean_discounted_return, value, 1e-9);
  EXPECT_EQ(listen.expected_standard_error, 0);
  EXPECT_EQ(listen.trials_at_step_limit, 3);  // listening never ends
}

// `go` ends in the absorbing `done` with probability 1/2, unobserved: a trial whose true state
// is done goes on while the belief still has mass on `wait` (until 2^-40 < 1e-12), so that
// every trial's expected return is the policy's value, sum_t (gamma / 2)^t.
constexpr const char* kHiddenEnd = R"(discount: 0.9
values: reward
states: wait done
actions: go
observations: nothing
start: wait
T: go : wait : wait 0.5
T: go : wait : done 0.5
T: go : done : done 1
O: go : * : nothing 1
R: go : wait : * : * 1
)";

TEST(Simulator, ExpectedReturnGoesOnUntilTheBeliefIsAbsorbed) {
  const Pomdp p = ParsePomdp(kHiddenEnd, "hidden_end");
  SimulationOptions sim;
  sim.num_trials = 200;
  sim.max_steps = 60;
  sim.seed = 8;
  const SimulationResult s = Simulate(p, Always(p, 0), sim);
  const double value = (1 - std::pow(0.45, 40)) / (1 - 0.45);
  EXPECT_NEAR(s.mean_expected_return, value, 1e-9);
  EXPECT_LT(s.expected_standard_error, 1e-9);
  ExpectSameValue(s);
  EXPECT_EQ(s.trials[0].steps.size(), 40u);
  EXPECT_EQ(s.trials_at_step_limit, 0);  // over after 40 of the 60 steps
}

}  // namespace
}  // namespace onral::plan
