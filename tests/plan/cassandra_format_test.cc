#include "plan/cassandra_format.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "common/csv.h"
#include "tests/testing/scratch.h"
#include "tiger.h"

namespace onral::plan {
namespace {

const char* kHeader2 = "discount: 0.9\nstates: 2\nactions: 2\nobservations: 2\n";

std::string WithIdentity(const std::string& rest) {
  return std::string(kHeader2) + "T: * identity\nO: * uniform\n" + rest;
}

TEST(CassandraFormat, ReadsTiger) {
  Pomdp p = ParsePomdp(kTigerPomdp, "tiger.pomdp");
  EXPECT_EQ(p.num_states(), 2);
  EXPECT_EQ(p.num_actions(), 3);
  EXPECT_EQ(p.num_observations(), 2);
  EXPECT_DOUBLE_EQ(p.discount(), 0.95);
  EXPECT_EQ(p.action_name(1), "open-left");
  EXPECT_DOUBLE_EQ(p.reward(0, 1), -100);
  EXPECT_DOUBLE_EQ(p.reward(1, 1), 10);
  EXPECT_DOUBLE_EQ(p.reward(0, 0), -1);
  EXPECT_DOUBLE_EQ(p.observation_probability(0, 0, 1), 0.15);
  EXPECT_DOUBLE_EQ(p.initial_belief()[1], 0.5);
  ASSERT_EQ(p.transitions(1, 0).size(), 2u);
  EXPECT_DOUBLE_EQ(p.transitions(1, 0)[1].probability, 0.5);
}

TEST(CassandraFormat, CountsGiveNumberNames) {
  Pomdp p = ParsePomdp(WithIdentity(""), "m");
  EXPECT_EQ(p.state_name(1), "1");
  EXPECT_EQ(p.FindAction("0"), 0);
}

TEST(CassandraFormat, CostValuesAreNegated) {
  Pomdp p = ParsePomdp(std::string("values: cost\n") + WithIdentity("R: 1 : 0 : * : * 4\n"), "m");
  EXPECT_DOUBLE_EQ(p.reward(0, 1), -4);
  EXPECT_DOUBLE_EQ(p.reward(0, 0), 0);
}

TEST(CassandraFormat, StartForms) {
  const std::string base = "discount: 0.9\nstates: a b c\nactions: x\nobservations: o\n";
  const std::string body = "T: x identity\nO: x uniform\n";
  auto start = [&](const std::string& line) {
    return ParsePomdp(base + line + "\n" + body, "m").initial_belief();
  };
  EXPECT_EQ(start("start: 0.2 0.3 0.5"), (std::vector<double>{0.2, 0.3, 0.5}));
  EXPECT_EQ(start("start: b"), (std::vector<double>{0, 1, 0}));
  EXPECT_EQ(start("start: 2"), (std::vector<double>{0, 0, 1}));
  EXPECT_EQ(start("start: uniform")[0], 1.0 / 3);
  EXPECT_EQ(start("start include: a c"), (std::vector<double>{0.5, 0, 0.5}));
  EXPECT_EQ(start("start exclude: a"), (std::vector<double>{0, 0.5, 0.5}));
  // Default without start: uniform.
  EXPECT_DOUBLE_EQ(ParsePomdp(base + body, "m").initial_belief()[2], 1.0 / 3);
}

TEST(CassandraFormat, TransitionForms) {
  const std::string base =
      "discount: 0.9\nstates: a b\nactions: x y\nobservations: o p\nO: * uniform\n";
  // Matrix, then a row overrides, then a single entry overrides the row.
  Pomdp p = ParsePomdp(base +
                           "T: x\n0.1 0.9\n0.2 0.8\n"
                           "T: x : b\n0.3 0.7\n"
                           "T: x : b : a 0.6\nT: x : b : b 0.4\n"
                           "T: y uniform\n",
                       "m");
  EXPECT_DOUBLE_EQ(p.transitions(0, 0)[0].probability, 0.1);
  EXPECT_DOUBLE_EQ(p.transitions(0, 1)[0].probability, 0.6);
  EXPECT_DOUBLE_EQ(p.transitions(0, 1)[1].probability, 0.4);
  EXPECT_DOUBLE_EQ(p.transitions(1, 1)[0].probability, 0.5);
  // Wildcards on every position, and a row with 'uniform'.
  Pomdp q = ParsePomdp(base + "T: * : * : * 0\nT: * : * : a 1\nT: y : a uniform\n", "m");
  EXPECT_EQ(q.transitions(0, 1).size(), 1u);
  EXPECT_EQ(q.transitions(0, 1)[0].state, 0);
  EXPECT_EQ(q.transitions(1, 0).size(), 2u);
}

TEST(CassandraFormat, ObservationForms) {
  const std::string base =
      "discount: 0.9\nstates: a b\nactions: x y\nobservations: o p\nT: * identity\n";
  Pomdp p = ParsePomdp(base +
                           "O: x\n0.1 0.9\n0.2 0.8\n"
                           "O: x : b\n0.3 0.7\n"
                           "O: * : a : o 1\nO: * : a : p 0\n"
                           "O: y : b uniform\n",
                       "m");
  EXPECT_DOUBLE_EQ(p.observation_probability(0, 0, 0), 1);
  EXPECT_DOUBLE_EQ(p.observation_probability(0, 1, 0), 0.3);
  EXPECT_DOUBLE_EQ(p.observation_probability(1, 1, 1), 0.5);
}

TEST(CassandraFormat, RewardFormsAndExpectation) {
  const std::string base =
      "discount: 0.9\nstates: a b\nactions: x\nobservations: o p\nT: x\n0.25 0.75\n0 1\nO: x\n0.5 "
      "0.5\n0 1\n";
  // R depends on the end state and observation: R(a, x) = E over s' and z.
  Pomdp p = ParsePomdp(base + "R: x : a : * : * 2\nR: x : a : b : p 10\n", "m");
  // From a: s'=a (0.25): 2; s'=b (0.75), z=p (1.0): 10.
  EXPECT_DOUBLE_EQ(p.reward(0, 0), 0.25 * 2 + 0.75 * 10);
  // A later full-wildcard entry overrides the refined one.
  Pomdp q = ParsePomdp(base + "R: x : a : b : p 10\nR: x : * : * : * 3\n", "m");
  EXPECT_DOUBLE_EQ(q.reward(0, 0), 3);
  // Row over observations and matrix over end states x observations.
  Pomdp r = ParsePomdp(base + "R: x : a : a\n4 8\nR: x : b\n1 2\n3 5\n", "m");
  EXPECT_DOUBLE_EQ(r.reward(0, 0), 0.25 * (0.5 * 4 + 0.5 * 8));
  EXPECT_DOUBLE_EQ(r.reward(1, 0), 5);
}

TEST(CassandraFormat, CommentsAnywhere) {
  Pomdp p = ParsePomdp(
      "# header\ndiscount: 0.5 # half\nstates: 1\nactions: 1 # one\nobservations: 1\n"
      "T: 0 identity # self\nO: 0 uniform\n# end\n",
      "m");
  EXPECT_DOUBLE_EQ(p.discount(), 0.5);
}

TEST(CassandraFormat, WriteReadRoundTrip) {
  Pomdp p = ParsePomdp(std::string(kTigerPomdp) +
                           "R: listen : tiger-left : * : * -0.1000000000000000055511151231257827\n",
                       "tiger.pomdp");
  Pomdp q = ParsePomdp(FormatPomdp(p), "written.pomdp");
  EXPECT_EQ(q.state_names(), p.state_names());
  EXPECT_EQ(q.action_names(), p.action_names());
  EXPECT_EQ(q.observation_names(), p.observation_names());
  EXPECT_EQ(q.discount(), p.discount());
  EXPECT_EQ(q.initial_belief(), p.initial_belief());
  for (int a = 0; a < p.num_actions(); ++a) {
    for (int s = 0; s < p.num_states(); ++s) {
      EXPECT_EQ(q.reward(s, a), p.reward(s, a));
      ASSERT_EQ(q.transitions(a, s).size(), p.transitions(a, s).size());
      for (std::size_t k = 0; k < p.transitions(a, s).size(); ++k) {
        EXPECT_EQ(q.transitions(a, s)[k].probability, p.transitions(a, s)[k].probability);
      }
      for (int z = 0; z < p.num_observations(); ++z) {
        EXPECT_EQ(q.observation_probability(a, s, z), p.observation_probability(a, s, z));
      }
    }
  }
  EXPECT_EQ(FormatPomdp(q), FormatPomdp(p));
}

std::string ErrorOf(const std::string& text) {
  try {
    ParsePomdp(text, "bad.pomdp");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

TEST(CassandraFormat, MalformedFilesNameTheLine) {
  const std::string h = "discount: 0.9\nstates: a b\nactions: x\nobservations: o\n";  // lines 1-4
  EXPECT_EQ(ErrorOf(h + "T: x : a : c 1\n"), "bad.pomdp:5: unknown state 'c'");
  EXPECT_EQ(ErrorOf(h + "T: y identity\n"), "bad.pomdp:5: unknown action 'y'");
  EXPECT_EQ(ErrorOf(h + "T: x : a\n0.5 abc\n"), "bad.pomdp:6: expected a probability, got 'abc'");
  EXPECT_EQ(ErrorOf(h + "T: x : a\n0.5 1.5\n"), "bad.pomdp:6: a probability 1.5 is not in [0, 1]");
  EXPECT_EQ(ErrorOf(h + "T: x : a\n0.5\nO: x uniform\n"),
            "bad.pomdp:7: expected 2 numbers for a row of T, got 1");
  EXPECT_EQ(ErrorOf(h + "Q: x\n"), "bad.pomdp:5: expected T:, O: or R:, got 'Q'");
  EXPECT_EQ(ErrorOf("discount: 0.9\nvalues: money\n"),
            "bad.pomdp:2: values must be 'reward' or 'cost', got 'money'");
  EXPECT_EQ(ErrorOf("discount: 1.5\n"), "bad.pomdp:1: discount must be in (0, 1]");
  EXPECT_EQ(ErrorOf("states: a a\n"), "bad.pomdp:1: duplicate name 'a' in states");
  EXPECT_EQ(ErrorOf("discount: 0.9\nactions: x\nobservations: o\nT: x identity\n"),
            "bad.pomdp:4: missing 'states:'");
  EXPECT_EQ(ErrorOf(h + "start: 0.5\nT: x identity\n"),
            "bad.pomdp:5: start: expected 2 probabilities, 'uniform' or a state, got 1 items");
  EXPECT_EQ(ErrorOf(h + "T: x identity\nO: x : a : o\n"),
            "bad.pomdp:6: unexpected end of file, expected a probability");
  EXPECT_EQ(ErrorOf(h + "T: x identity\nR: x\n"),
            "bad.pomdp:6: R: needs at least the action and the start state");
  EXPECT_EQ(ErrorOf(h + "T: x identity\nO: x uniform\nstates: 3\n"),
            "bad.pomdp:7: 'states' after the first T/O/R entry");
  // Rows that do not sum to 1 name the line that last set them, action, state and sum.
  EXPECT_EQ(ErrorOf(h + "T: x : a : a 0.5\nT: x : b : b 1\nO: x uniform\n"),
            "bad.pomdp:5: T(action x, state a, .) sums to 0.5, not 1");
  EXPECT_EQ(ErrorOf(h + "T: x : a : a 1\nO: x uniform\n"),
            "bad.pomdp: T(action x, state b, .) sums to 0, not 1 (no entry sets it)");
}

TEST(CassandraFormat, CountsThatDoNotFitAreErrors) {
  const std::string rest = "actions: x\nobservations: o\nT: x identity\nO: x uniform\n";
  auto with_states = [&](const std::string& states) {
    return ErrorOf("discount: 0.9\nstates: " + states + "\n" + rest);
  };
  EXPECT_EQ(with_states("999999999999"),
            "bad.pomdp:2: the number of states 999999999999 is too large (at most 1000000)");
  EXPECT_EQ(with_states("3000000000"),
            "bad.pomdp:2: the number of states 3000000000 is too large (at most 1000000)");
  EXPECT_EQ(
      with_states("99999999999999999999999"),
      "bad.pomdp:2: the number of states 99999999999999999999999 is too large (at most 1000000)");
  EXPECT_EQ(with_states("-3"), "bad.pomdp:2: the number of states must be positive, got -3");
  EXPECT_EQ(with_states("0"), "bad.pomdp:2: the number of states must be positive");
  EXPECT_EQ(with_states("2.5"),
            "bad.pomdp:2: the number of states must be a whole number, got 2.5");
  EXPECT_EQ(ParsePomdp("discount: 0.9\nstates: inf\n" + rest, "m").state_name(0), "inf");  // a name
  EXPECT_EQ(ErrorOf("discount: 0.9\nstates: 2\nactions: 2\nobservations: 99999999999\n"),
            "bad.pomdp:4: the number of observations 99999999999 is too large (at most 1000000)");
  // Each count fits, the tables do not: refused before they are allocated.
  EXPECT_EQ(
      ErrorOf("discount: 0.9\nstates: 100000\nactions: 3\nobservations: 2\n"),
      "bad.pomdp:3: T would need |S|*|A|*|S| = 30000000000 entries (100000 states, 3 actions, 2 "
      "observations), more than the 250000000 this parser holds");
  EXPECT_EQ(
      ErrorOf("discount: 0.9\nstates: 10\nobservations: 1000000\nactions: 30\n"),
      "bad.pomdp:4: O would need |S|*|A|*|O| = 300000000 entries (10 states, 30 actions, 1000000 "
      "observations), more than the 250000000 this parser holds");
  // A count at the limit of its own is fine when the tables fit.
  EXPECT_EQ(
      ParsePomdp("discount: 0.9\nstates: 1\nactions: 1\nobservations: 1000000\nT: 0 identity\n"
                 "O: 0 : 0 : 0 1\n",
                 "m")
          .num_observations(),
      1000000);
}

TEST(CassandraFormat, NonFiniteNumbersAreErrors) {
  const std::string h = "discount: 0.9\nstates: a b\nactions: x\nobservations: o\n";  // lines 1-4
  const std::string body = "T: x identity\nO: x uniform\n";                           // lines 5-6
  EXPECT_EQ(ErrorOf(h + "T: x : a : a nan\n"), "bad.pomdp:5: a probability nan is not in [0, 1]");
  EXPECT_EQ(ErrorOf(h + "T: x : a\ninf 0\n"), "bad.pomdp:6: a probability inf is not in [0, 1]");
  EXPECT_EQ(ErrorOf(h + "start: nan 1\n" + body),
            "bad.pomdp:5: start probability nan is not in [0, 1]");
  EXPECT_EQ(ErrorOf(h + body + "R: x : a : * : * nan\n"), "bad.pomdp:7: reward nan is not finite");
  EXPECT_EQ(ErrorOf(h + body + "R: x : a : * : * -inf\n"),
            "bad.pomdp:7: reward -inf is not finite");
  EXPECT_EQ(ErrorOf(h + body + "R: x : a : a\n1e308\n"),
            "bad.pomdp:8: reward 1e+308 exceeds 1e+100 in magnitude");
  EXPECT_EQ(ErrorOf(h + body + "R: x : * : * : * -1e101\n"),
            "bad.pomdp:7: reward -1e+101 exceeds 1e+100 in magnitude");
  EXPECT_EQ(ErrorOf("discount: nan\n"), "bad.pomdp:1: discount must be in (0, 1]");
  // The largest allowed reward keeps every bound finite.
  EXPECT_DOUBLE_EQ(ParsePomdp(h + body + "R: x : a : * : * 1e100\n", "m").reward(0, 0), 1e100);
}

TEST(CassandraFormat, RowsWithinTheToleranceAreRenormalised) {
  const std::string h =
      "discount: 0.9\nstates: a b\nactions: x\nobservations: o p\nO: x uniform\n";  // 1-5
  // Off by 1e-6 (as in files printed with 6 digits): divided by its sum, reported once.
  std::vector<std::string> warnings;
  Pomdp p =
      ParsePomdp(h + "T: x : a\n0.500001 0.5\nT: x : b\n0.5 0.500001\n", "near.pomdp", &warnings);
  EXPECT_NEAR(p.transitions(0, 0)[0].probability + p.transitions(0, 0)[1].probability, 1, 1e-15);
  EXPECT_DOUBLE_EQ(p.transitions(0, 0)[0].probability, 0.500001 / 1.000001);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0],
            "near.pomdp: 2 rows of T, O or start summed to 1 only within 1e-05 and were divided by "
            "their sums "
            "(the first: near.pomdp:6: T(action x, state a, .) sums to 1.0000010000000001)");
  // Within Pomdp::kTolerance a row stays exactly as written, without a warning.
  warnings.clear();
  Pomdp q = ParsePomdp(h + "T: x : a\n0.5000001 0.5\nT: x : b\n0 1\n", "m", &warnings);
  EXPECT_EQ(q.transitions(0, 0)[0].probability, 0.5000001);
  EXPECT_TRUE(warnings.empty());
  // Off by 1e-3: rejected, naming the line and the row.
  EXPECT_EQ(ErrorOf(h + "T: x : a\n0.501 0.5\nT: x : b\n0 1\n"),
            "bad.pomdp:6: T(action x, state a, .) sums to 1.001, not 1");
  EXPECT_EQ(ErrorOf("discount: 0.9\nstates: a b\nactions: x\nobservations: o p\nT: x identity\n"
                    "O: x : b\n0.25 0.5\nO: x : a\n0.5 0.5\n"),
            "bad.pomdp:6: O(action x, state b, .) sums to 0.75, not 1");
  EXPECT_EQ(
      ErrorOf(
          "discount: 0.9\nstates: a b\nactions: x\nobservations: o\nstart: 0.6 0.6\nT: x identity\n"
          "O: x uniform\n"),
      "bad.pomdp:5: the start distribution sums to 1.2, not 1");
}

TEST(CassandraFormat, SectionsGivenTwiceAreErrors) {
  const std::string h = "states: a b\nactions: x\nobservations: o\n";
  const std::string body = "T: x identity\nO: x uniform\n";
  EXPECT_EQ(ErrorOf("discount: 0.9\ndiscount: 0.5\n" + h + body),
            "bad.pomdp:2: discount declared twice");
  EXPECT_EQ(ErrorOf("discount: 0.9\nvalues: reward\nvalues: cost\n" + h + body),
            "bad.pomdp:3: values declared twice");
  EXPECT_EQ(ErrorOf("discount: 0.9\n" + h + "start: a\nstart: b\n" + body),
            "bad.pomdp:6: start declared twice");
  EXPECT_EQ(ErrorOf("discount: 0.9\n" + h + "actions: y\n" + body),
            "bad.pomdp:5: actions declared twice");
  EXPECT_EQ(ErrorOf(""), "bad.pomdp:1: no model: the file is empty or holds only comments");
  EXPECT_EQ(ErrorOf("# only\n# comments\n"),
            "bad.pomdp:1: no model: the file is empty or holds only comments");
  EXPECT_EQ(ErrorOf("discount: 0.9\n" + h + "T: x"),
            "bad.pomdp:5: expected 4 numbers for a matrix of T, got 0");
}

TEST(CassandraFormat, ManyRefinedRewardsKeepTheLastEntry) {
  // A matrix of R (more entries than the short scan), then single entries that override it.
  const std::string h =
      "discount: 0.9\nstates: 5\nactions: x\nobservations: 4\nT: x uniform\nO: x uniform\n";
  std::string matrix = "R: x : 0\n";
  for (int i = 0; i < 20; ++i) matrix += std::to_string(i) + (i % 4 == 3 ? "\n" : " ");
  Pomdp p = ParsePomdp(h + matrix + "R: x : 0 : 4 : * 100\nR: x : 0 : 4 : 3 -100\n", "m");
  // Rows 0-3 of the matrix: mean 1.5 + 4 n; row 4: 100 three times, -100 once.
  double expected = 0;
  for (int n = 0; n < 4; ++n) expected += 0.2 * (1.5 + 4 * n);
  expected += 0.2 * (3 * 100 - 100) / 4.0;
  EXPECT_NEAR(p.reward(0, 0), expected, 1e-12);
}

TEST(CassandraFormat, ByteOrderMarkAndWildcardNames) {
  const std::string body =
      "states: a b\nactions: x\nobservations: o\nT: x identity\nO: x uniform\n";
  EXPECT_EQ(ParsePomdp("\xEF\xBB\xBF"
                       "discount: 0.9\n" +
                           body,
                       "m")
                .num_states(),
            2);
  EXPECT_EQ(ErrorOf("discount: 0.9\nstates: a *\n"),
            "bad.pomdp:2: '*' (the wildcard) cannot name one of the states");
}

TEST(CassandraFormat, NamesThatCannotBeReadBackAreNotWritten) {
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger.pomdp");
  for (const std::string bad : {"open left", "open:left", "#left", "*", ""}) {
    PomdpSpec spec = tiger.spec();
    spec.actions[1] = bad;
    EXPECT_THROW(FormatPomdp(Pomdp(spec)), std::invalid_argument) << bad;
  }
  PomdpSpec one =
      ParsePomdp(
          "discount: 0.9\nstates: s\nactions: 1\nobservations: o\nT: 0 identity\nO: 0 uniform\n",
          "m")
          .spec();
  one.states = {"7"};  // would read back as a count of 7 states
  try {
    FormatPomdp(Pomdp(one));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "states name '7' cannot be written to a .pomdp file");
  }
}

TEST(CassandraFormat, FilesThatAreNotFilesAreNamed) {
  const std::string dir = onral::testing::ScratchRoot().string();
  auto error_of = [](const std::string& path) {
    try {
      ReadPomdpFile(path);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of(dir), dir + ": is a directory");
  EXPECT_EQ(error_of(dir + "/plan_no_such_model.pomdp"),
            dir + "/plan_no_such_model.pomdp: cannot open");
}

}  // namespace
}  // namespace onral::plan
