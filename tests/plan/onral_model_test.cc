#include "plan/onral_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "onral_test_model.h"
#include "plan/cassandra_format.h"
#include "plan/solver.h"
#include "tests/testing/scratch.h"
#include "tiger.h"

namespace onral::plan {
namespace {

const std::vector<std::string> kBehaviors = {"look",  "grasp",    "lift_slow",
                                             "shake", "low_drop", "push"};

OnralModelOptions Options(int n) {
  OnralModelOptions o;
  for (int i = 0; i < n; ++i) o.attributes.push_back("a" + std::to_string(i));
  o.costs = Cy101Costs();
  return o;
}

double Probability(const Pomdp& p, int a, int s, int next) {
  for (const Transition& t : p.transitions(a, s)) {
    if (t.state == next) return t.probability;
  }
  return 0;
}

TEST(OnralModel, StatesActionsObservationsLegality) {
  Pomdp p = BuildOnralModel(UniformTheta({"a0", "a1"}, kBehaviors, 0.8), Options(2));
  EXPECT_EQ(p.num_states(), 5 * 4 + 1);
  EXPECT_EQ(p.num_actions(), 6 + 4);
  EXPECT_EQ(p.num_observations(), 4 + 1);
  EXPECT_EQ(p.state_name(p.num_states() - 1), "term");
  const int x0_10 = p.FindState("x0_10"), x1_10 = p.FindState("x1_10"),
            x2_10 = p.FindState("x2_10");
  const int x3_10 = p.FindState("x3_10"), x4_10 = p.FindState("x4_10");
  const int look = p.FindAction("look"), grasp = p.FindAction("grasp"), push = p.FindAction("push");
  const int drop = p.FindAction("low_drop");
  EXPECT_TRUE(p.legal(x0_10, look));
  EXPECT_TRUE(p.legal(x4_10, look));
  EXPECT_FALSE(p.legal(x1_10, look));  // look cannot repeat until the object is put back
  EXPECT_TRUE(p.legal(x1_10, push));
  EXPECT_FALSE(p.legal(x2_10, push));
  EXPECT_TRUE(p.legal(x3_10, drop));
  EXPECT_TRUE(p.legal(x0_10, p.FindAction("report_10")));
  // Success 0.95 moves x and keeps y; failure stays.
  EXPECT_DOUBLE_EQ(Probability(p, look, x0_10, x1_10), 0.95);
  EXPECT_DOUBLE_EQ(Probability(p, look, x0_10, x0_10), 0.05);
  EXPECT_DOUBLE_EQ(Probability(p, grasp, x1_10, x2_10), 0.95);
  EXPECT_DOUBLE_EQ(Probability(p, drop, x3_10, x4_10), 0.95);
  EXPECT_DOUBLE_EQ(Probability(p, push, x1_10, x1_10), 1.0);
  // Illegal: self-loop costing ten times the report reward.
  EXPECT_DOUBLE_EQ(Probability(p, push, x0_10, x0_10), 1.0);
  EXPECT_DOUBLE_EQ(p.reward(x0_10, push), -3000);
  // Observations (Eq. 3): y = (1, 0) under Theta diagonal 0.8.
  const int z_10 = p.FindObservation("z_10"), z_01 = p.FindObservation("z_01"),
            none = p.FindObservation("none");
  EXPECT_NEAR(p.observation_probability(grasp, x2_10, z_10), 0.8 * 0.8, 1e-12);
  EXPECT_NEAR(p.observation_probability(grasp, x2_10, z_01), 0.2 * 0.2, 1e-12);
  EXPECT_NEAR(p.observation_probability(grasp, x1_10, none), 1.0, 1e-12);  // failed grasp
  EXPECT_NEAR(p.observation_probability(push, x1_10, none), 0.05, 1e-12);
  EXPECT_NEAR(p.observation_probability(push, x1_10, z_10), 0.95 * 0.64, 1e-12);
  // Rewards: costs (CY101 names map to roles), reports +-300 into term.
  EXPECT_DOUBLE_EQ(p.reward(x2_10, p.FindAction("lift_slow")), -2.6);
  EXPECT_DOUBLE_EQ(p.reward(x1_10, push), -4.5);
  EXPECT_DOUBLE_EQ(p.reward(x3_10, p.FindAction("report_10")), 300);
  EXPECT_DOUBLE_EQ(p.reward(x3_10, p.FindAction("report_11")), -300);
  EXPECT_DOUBLE_EQ(Probability(p, p.FindAction("report_11"), x3_10, p.num_states() - 1), 1.0);
  EXPECT_DOUBLE_EQ(p.initial_belief()[p.FindState("x0_00")], 0.25);
}

TEST(OnralModel, RelaxationsMapEachAttribute) {
  OnralModelOptions o = Options(2);
  const Pomdp joint = BuildOnralModel(UniformTheta(o.attributes, kBehaviors, 0.8), o);
  const auto relaxations = BuildOnralRelaxations(UniformTheta(o.attributes, kBehaviors, 0.8), o);
  ASSERT_EQ(relaxations.size(), 3u);  // each attribute, then both: the model itself
  {
    const AttributeRelaxation& both = relaxations[2];
    ASSERT_EQ(both.pomdp->num_states(), joint.num_states());
    for (int s = 0; s < joint.num_states(); ++s) {
      EXPECT_EQ(both.pomdp->state_name(both.state_map[s]), joint.state_name(s));
    }
    for (int a = 0; a < joint.num_actions(); ++a) {
      EXPECT_EQ(both.pomdp->action_name(both.action_map[a]), joint.action_name(a));
      for (int s = 0; s < joint.num_states(); ++s)
        EXPECT_EQ(both.pomdp->reward(s, a), joint.reward(s, a));
    }
  }
  for (int i = 0; i < 2; ++i) {
    const AttributeRelaxation& r = relaxations[i];
    const Pomdp& q = *r.pomdp;
    EXPECT_EQ(q.num_states(), 11);  // x0..x4 x {0,1}, term
    EXPECT_EQ(q.num_actions(), 8);  // 6 behaviors, report_0, report_1
    EXPECT_EQ(q.num_observations(), 3);
    // x3_01 (bit 0 = 0, bit 1 = 1) -> x3_<bit i>.
    const int s = joint.FindState("x3_01");
    EXPECT_EQ(q.state_name(r.state_map[s]), i == 0 ? "x3_0" : "x3_1");
    EXPECT_EQ(q.state_name(r.state_map[joint.FindState("term")]), "term");
    EXPECT_EQ(q.action_name(r.action_map[joint.FindAction("report_10")]),
              i == 0 ? "report_1" : "report_0");
    EXPECT_EQ(q.action_name(r.action_map[joint.FindAction("shake")]), "shake");
    EXPECT_EQ(q.observation_name(r.observation_map[joint.FindObservation("z_01")]),
              i == 0 ? "z_0" : "z_1");
    EXPECT_EQ(q.observation_name(r.observation_map[joint.FindObservation("none")]), "none");
    // Rewards: a right bit pays 300 (the joint pays it only when both are right), costs equal.
    EXPECT_EQ(q.reward(r.state_map[s], q.FindAction(i == 0 ? "report_0" : "report_1")), 300);
    EXPECT_EQ(q.reward(r.state_map[s], q.FindAction("shake")), -Cy101Costs()["shake"]);
  }
}

TEST(OnralModel, ShapingVanishesWithZeroWeights) {
  auto theta = UniformTheta({"a0"}, kBehaviors, 0.8, 50);
  OnralModelOptions plain = Options(1);
  Pomdp base = BuildOnralModel(theta, plain);
  OnralModelOptions shaped = Options(1);
  shaped.itrs = {0.0, 0.0, 100.0};
  Pomdp same = BuildOnralModel(theta, shaped);
  for (int a = 0; a < base.num_actions(); ++a) {
    for (int s = 0; s < base.num_states(); ++s) EXPECT_EQ(same.reward(s, a), base.reward(s, a));
  }
  shaped.itrs = {2.0, 3.0, 100.0};
  Pomdp itrs = BuildOnralModel(theta, shaped);
  const int x1 = itrs.FindState("x1_1"), push = itrs.FindAction("push");
  // Ent = H(0.8) bits, IE = 50 / 100.
  const double entropy = -(0.8 * std::log2(0.8) + 0.2 * std::log2(0.2));
  EXPECT_NEAR(itrs.reward(x1, push), -4.5 + 2.0 * entropy - 3.0 * 0.5, 1e-12);
  EXPECT_EQ(itrs.reward(x1, itrs.FindAction("report_1")), 300);  // reports are not shaped
}

TEST(OnralModel, MissingPiecesAreNamed) {
  auto theta = UniformTheta({"a0"}, {"look"}, 0.8);
  OnralModelOptions o = Options(2);
  EXPECT_THROW(BuildOnralModel(theta, o), std::invalid_argument);
  try {
    BuildOnralModel(theta, o);
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(
        e.what(),
        "On-RAL model: observation model has no entry for attribute 'a1' under behavior 'look'");
  }
  OnralModelOptions no_cost = Options(1);
  no_cost.costs.erase("look");
  EXPECT_THROW(BuildOnralModel(theta, no_cost), std::invalid_argument);
}

TEST(OnralModel, FileRoundTripKeepsTheModel) {
  Pomdp p = BuildOnralModel(UniformTheta({"a0", "a1"}, kBehaviors, 0.7), Options(2));
  Pomdp q = ParsePomdp(FormatPomdp(p), "onral.pomdp");
  EXPECT_EQ(q.num_states(), p.num_states());
  EXPECT_FALSE(q.has_legality_mask());
  for (int a = 0; a < p.num_actions(); ++a) {
    for (int s = 0; s < p.num_states(); ++s) {
      EXPECT_EQ(q.reward(s, a), p.reward(s, a));
      for (int z = 0; z < p.num_observations(); ++z) {
        EXPECT_EQ(q.observation_probability(a, s, z), p.observation_probability(a, s, z));
      }
    }
  }
}

// A .pomdp file of an On-RAL model gets its relaxations back from the names (the solver
// accepts every one); in memory they equal the builder's; other files get none.
TEST(OnralModel, RelaxationsFromNames) {
  OnralModelOptions o = Options(3);
  o.itrs.alpha = 2;  // shaped rewards depend on y: the relaxations take their maxima
  o.itrs.beta = 1;
  const auto theta = UniformTheta(o.attributes, kBehaviors, 0.8, 3);
  const Pomdp p = BuildOnralModel(theta, o);
  const auto built = BuildOnralRelaxations(theta, o);
  const auto recovered = RelaxationsFromNames(p);
  ASSERT_EQ(recovered.size(), built.size());
  ASSERT_EQ(built.size(), 7u);  // 3 singles, 3 pairs, all three
  for (std::size_t k = 0; k < built.size(); ++k) {
    EXPECT_EQ(recovered[k].state_map, built[k].state_map);
    EXPECT_EQ(recovered[k].action_map, built[k].action_map);
    EXPECT_EQ(recovered[k].observation_map, built[k].observation_map);
    const Pomdp& a = *recovered[k].pomdp;
    const Pomdp& b = *built[k].pomdp;
    ASSERT_EQ(a.num_states(), b.num_states());
    for (int act = 0; act < a.num_actions(); ++act) {
      for (int t = 0; t < a.num_states(); ++t) {
        if (!b.legal(t, act))
          continue;  // the builder's illegal rows are self-loops too, unmasked here
        EXPECT_NEAR(a.reward(t, act), b.reward(t, act), 1e-12);
        for (int z = 0; z < a.num_observations(); ++z) {
          EXPECT_NEAR(a.observation_probability(act, t, z), b.observation_probability(act, t, z),
                      1e-12);
        }
      }
    }
  }
  const Pomdp file = ParsePomdp(FormatPomdp(p), "onral.pomdp");
  SolverOptions options;
  options.max_iterations = 5;
  options.relaxations = RelaxationsFromNames(file);
  EXPECT_EQ(SolvePomdp(file, options).num_relaxations_used, 7);
  EXPECT_TRUE(RelaxationsFromNames(ParsePomdp(kTigerPomdp, "tiger")).empty());
  // Renamed states: not the layout, no relaxations.
  PomdpSpec spec = p.spec();
  spec.states[1] = "x0_999";
  EXPECT_TRUE(RelaxationsFromNames(Pomdp(spec)).empty());
}

TEST(OnralModel, ReadsActionCosts) {
  const std::string dir = onral::testing::ScratchRoot().string();
  const std::string csv = dir + "/plan_costs.txt", spaced = dir + "/plan_costs_spaced.txt";
  std::ofstream(csv) << "look,0.8,0.8\ngrasp,4.3,22.0\n";
  std::ofstream(spaced) << "grasp 4.5\nlift x\n";
  auto costs = ReadActionCosts(csv);
  EXPECT_DOUBLE_EQ(costs.at("grasp"), 4.3);
  try {
    ReadActionCosts(spaced);
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_EQ(std::string(e.what()),
              spaced + ":2: cost of lift: expected a finite number >= 0, got 'x'");
  }
}

TEST(OnralModel, BadCostsNameTheFileAndLine) {
  const std::string dir = onral::testing::ScratchRoot().string();
  const std::string path = dir + "/plan_bad_costs.txt";
  auto error_of = [&](const std::string& text) {
    std::ofstream(path) << text;
    try {
      ReadActionCosts(path);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("look 0.5\ngrasp 4\nlook 0.7\n"),
            path + ":3: behavior look given twice (first on line 1)");
  EXPECT_EQ(error_of("behavior,cost\nlook,0.5\nlook,1\n"),
            path + ":3: behavior look given twice (first on line 2)");
  EXPECT_EQ(error_of("look 0.5\ngrasp nan\n"),
            path + ":2: cost of grasp: expected a finite number >= 0, got 'nan'");
  EXPECT_EQ(error_of("look inf\n"),
            path + ":1: cost of look: expected a finite number >= 0, got 'inf'");
  EXPECT_EQ(error_of("look -1\n"),
            path + ":1: cost of look: expected a finite number >= 0, got '-1'");
  EXPECT_EQ(error_of("look 1e300\n"),
            path + ":1: cost of look: expected a finite number >= 0, got '1e300'");
  EXPECT_EQ(error_of("behavior,cost\n"), path + ": no behavior cost");
  EXPECT_EQ(error_of("look 0.5\n"), "no error");
  try {
    ReadActionCosts(dir);
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_EQ(std::string(e.what()), dir + ": is a directory");
  }
}

TEST(OnralModel, OptionsOutOfRangeAreNamed) {
  const auto theta = UniformTheta({"a0", "a1"}, kBehaviors, 0.8);
  auto error_of = [&](const OnralModelOptions& options) {
    try {
      BuildOnralModel(theta, options);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  OnralModelOptions twice = Options(2);
  twice.attributes = {"a0", "a0"};
  EXPECT_EQ(error_of(twice), "OnralModelOptions::attributes: an attribute is given twice");
  OnralModelOptions nan_alpha = Options(1);
  nan_alpha.itrs.alpha = std::nan("");
  EXPECT_EQ(error_of(nan_alpha),
            "ItrsOptions::alpha and beta must be finite, at most 1e6 in magnitude");
  OnralModelOptions nan_cost = Options(1);
  nan_cost.costs["look"] = std::nan("");
  EXPECT_EQ(error_of(nan_cost),
            "OnralModelOptions::costs: the cost of look is nan, not a finite number >= 0");
  OnralModelOptions discount = Options(1);
  discount.discount = std::nan("");
  EXPECT_EQ(error_of(discount), "OnralModelOptions::discount must be in (0, 1]");
}

}  // namespace
}  // namespace onral::plan
