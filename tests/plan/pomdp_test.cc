#include "plan/pomdp.h"

#include <gtest/gtest.h>

#include <cmath>

#include "plan/belief.h"
#include "plan/cassandra_format.h"
#include "tiger.h"

namespace onral::plan {
namespace {

PomdpSpec OneStateSpec() {
  PomdpSpec spec;
  spec.states = {"s"};
  spec.actions = {"a"};
  spec.observations = {"o", "p"};
  spec.transitions = {{{{0, 1.0}}}};
  spec.observation_probabilities = {{0.5, 0.5}};
  spec.rewards = {{1.0}};
  spec.initial_belief = {1.0};
  return spec;
}

std::string ErrorOf(PomdpSpec spec) {
  try {
    Pomdp p(std::move(spec));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(Pomdp, ChecksRowsOnConstruction) {
  EXPECT_EQ(ErrorOf(OneStateSpec()), "no error");
  PomdpSpec bad_t = OneStateSpec();
  bad_t.transitions[0][0][0].probability = 0.9;
  EXPECT_EQ(ErrorOf(bad_t), "POMDP: T(action a, state s, .) sums to 0.9, not 1");
  PomdpSpec bad_o = OneStateSpec();
  bad_o.observation_probabilities[0] = {0.5, 0.6};
  EXPECT_EQ(ErrorOf(bad_o), "POMDP: O(action a, state s, .) sums to 1.1, not 1");
  PomdpSpec bad_b = OneStateSpec();
  bad_b.initial_belief = {0.5};
  EXPECT_EQ(ErrorOf(bad_b), "POMDP: initial belief sums to 0.5, not 1");
  PomdpSpec bad_legal = OneStateSpec();
  bad_legal.legal = {{0}};
  EXPECT_EQ(ErrorOf(bad_legal), "POMDP: state s has no legal action");
  PomdpSpec bad_size = OneStateSpec();
  bad_size.rewards = {};
  EXPECT_EQ(ErrorOf(bad_size), "POMDP: rewards has 0 entries, expected 1");
}

TEST(Pomdp, RewardsThatOverflowAndNamesGivenTwiceAreRejected) {
  PomdpSpec huge = OneStateSpec();
  huge.rewards = {{1e308}};
  EXPECT_EQ(ErrorOf(huge), "POMDP: R(s, a) = 1e+308 exceeds 1e+100 in magnitude");
  PomdpSpec nan = OneStateSpec();
  nan.rewards = {{std::nan("")}};
  EXPECT_EQ(ErrorOf(nan), "POMDP: R(s, a) is not finite");
  PomdpSpec largest = OneStateSpec();
  largest.rewards = {{-1e100}};
  EXPECT_EQ(ErrorOf(largest), "no error");
  PomdpSpec twice = OneStateSpec();
  twice.observations = {"o", "o"};
  EXPECT_EQ(ErrorOf(twice), "POMDP: observation 'o' is given twice");
  PomdpSpec nan_p = OneStateSpec();
  nan_p.observation_probabilities = {{std::nan(""), 1.0}};
  EXPECT_EQ(ErrorOf(nan_p), "POMDP: O(action a, state s, .) = nan is not a probability");
}

TEST(Belief, TigerListenUpdate) {
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  std::vector<double> b = tiger.initial_belief();
  b = UpdateBelief(tiger, b, 0, 0);
  EXPECT_NEAR(b[0], 0.85, 1e-12);
  EXPECT_NEAR(b[0] + b[1], 1.0, 1e-12);
  b = UpdateBelief(tiger, b, 0, 0);  // 0.85^2 / (0.85^2 + 0.15^2)
  EXPECT_NEAR(b[0], 0.7225 / (0.7225 + 0.0225), 1e-12);
  EXPECT_NEAR(ObservationProbability(tiger, tiger.initial_belief(), 0, 1), 0.5, 1e-12);
}

TEST(Belief, ImpossibleObservationIsAClearError) {
  PomdpSpec spec = OneStateSpec();
  spec.observation_probabilities = {{1.0, 0.0}};
  Pomdp p(spec);
  try {
    UpdateBelief(p, {1.0}, 0, 1);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "observation 'p' is impossible after action 'a' from this belief (probability 0)");
  }
}

}  // namespace
}  // namespace onral::plan
