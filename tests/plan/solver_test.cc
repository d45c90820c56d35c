#include "plan/solver.h"

#include <gtest/gtest.h>

#include "plan/cassandra_format.h"
#include "plan/onral_model.h"
#include "plan/simulator.h"
#include "onral_test_model.h"
#include "tiger.h"

namespace onral::plan {
namespace {

constexpr double kTigerValue = 19.3713;  // optimal V(b0) of Tiger at discount 0.95

TEST(Solver, TigerBoundsBracketTheKnownValue) {
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SolverOptions options;
  options.target_gap = 1e-3;
  SolverResult r = SolvePomdp(tiger, options);
  EXPECT_EQ(r.termination, Termination::kConverged);
  EXPECT_LE(r.gap, 1e-3);
  EXPECT_LE(r.lower_bound, kTigerValue + 1e-3);
  EXPECT_GE(r.upper_bound, kTigerValue - 1e-3);
  EXPECT_NEAR(r.lower_bound, kTigerValue, 1e-3 * kTigerValue + 1e-3);
  EXPECT_NEAR(PolicyValue(r.policy, tiger.initial_belief()), r.lower_bound, 1e-9);
  EXPECT_EQ(r.num_groups, 1);
}

TEST(Solver, BoundsAreMonotoneOverIterations) {
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SolverOptions options;
  options.target_gap = 1e-6;
  options.max_iterations = 200;
  std::vector<SolverProgress> history;
  SolvePomdp(tiger, options, [&](const SolverProgress& p) { history.push_back(p); });
  ASSERT_GT(history.size(), 10u);
  for (std::size_t k = 1; k < history.size(); ++k) {
    EXPECT_GE(history[k].lower_bound, history[k - 1].lower_bound);
    EXPECT_LE(history[k].upper_bound, history[k - 1].upper_bound);
    EXPECT_LE(history[k].lower_bound, history[k].upper_bound);
  }
}

Pomdp OnralN2() {
  OnralModelOptions o;
  o.attributes = {"red", "empty"};
  o.costs = Cy101Costs();
  return BuildOnralModel(UniformTheta(o.attributes, {"look", "grasp", "lift", "shake", "drop", "push"}, 0.9), o);
}

TEST(Solver, OnralSimulatedReturnLiesWithinBounds) {
  Pomdp p = OnralN2();
  SolverOptions options;
  options.target_gap = 1e-2;
  SolverResult r = SolvePomdp(p, options);
  EXPECT_EQ(r.termination, Termination::kConverged);
  EXPECT_EQ(r.num_groups, 6);  // x0..x4 and term
  SimulationOptions sim;
  sim.num_trials = 10000;
  sim.seed = 3;
  SimulationResult s = Simulate(p, r.policy, sim);
  const double slack = 4 * s.standard_error;
  EXPECT_GE(s.mean_discounted_return, r.lower_bound - slack);
  EXPECT_LE(s.mean_discounted_return, r.upper_bound + slack);
  // The policy never chooses an illegal action.
  for (const TraceStep& step : s.trials[0].steps) EXPECT_TRUE(p.legal(step.state, step.action));
  // Same seed, same trials.
  EXPECT_EQ(Simulate(p, r.policy, sim).mean_discounted_return, s.mean_discounted_return);
}

TEST(Solver, FileModelAndSingleGroupAgree) {
  Pomdp p = OnralN2();
  SolverOptions options;
  options.target_gap = 1e-2;
  SolverResult masked = SolvePomdp(p, options);
  SolverResult file = SolvePomdp(ParsePomdp(FormatPomdp(p), "onral.pomdp"), options);
  EXPECT_EQ(file.num_groups, 6);  // the split is found from the file alone
  options.exploit_observable = false;
  SolverResult single = SolvePomdp(p, options);
  EXPECT_EQ(single.num_groups, 1);
  for (const SolverResult* r : {&file, &single}) {
    EXPECT_LE(r->lower_bound, masked.upper_bound + 1e-9);
    EXPECT_GE(r->upper_bound, masked.lower_bound - 1e-9);
  }
}

TEST(Solver, OptionsValidateThemselves) {
  SolverOptions options;
  options.max_seconds = 0;
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  try {
    SolvePomdp(tiger, options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SolverOptions::max_seconds must be > 0");
  }
}

}  // namespace
}  // namespace onral::plan
