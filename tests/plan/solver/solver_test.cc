#include "plan/solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "plan/belief.h"
#include "plan/cassandra_format.h"
#include "plan/onral_model.h"
#include "plan/simulator.h"
#include "tests/plan/onral_test_model.h"
#include "tests/plan/tiger.h"

namespace onral::plan {
namespace {

constexpr double kTigerValue = 19.3713;  // optimal V(b0) of Tiger at discount 0.95

// Options whose time limit no solve here reaches, on any machine or under sanitizers: the
// tests end their solves by gaps, iteration counts or SolverOptions::should_stop, so that
// their results do not depend on the machine's speed (speed is the benchmarks' business).
SolverOptions Untimed() {
  SolverOptions options;
  options.max_seconds = 3600;
  return options;
}

// A long solve of p to a relative gap of `gap`, the reference of a test.
SolverResult LongSolve(const Pomdp& p, double gap,
                       std::vector<AttributeRelaxation> relaxations = {}) {
  SolverOptions options = Untimed();
  options.target_gap = gap;
  options.relaxations = std::move(relaxations);
  return SolvePomdp(p, options);
}

TEST(Solver, TigerBoundsBracketTheKnownValue) {
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SolverOptions options = Untimed();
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

// The callback's last report is the result (a graph pass or a grid merged after the last
// trial reported too).
void ExpectLastReportIsTheResult(const std::vector<SolverProgress>& history,
                                 const SolverResult& r) {
  ASSERT_FALSE(history.empty());
  EXPECT_EQ(history.back().lower_bound, r.lower_bound);
  EXPECT_EQ(history.back().upper_bound, r.upper_bound);
  EXPECT_EQ(history.back().gap, r.gap);
}

TEST(Solver, BoundsAreMonotoneOverIterations) {
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SolverOptions options = Untimed();
  options.target_gap = 1e-6;
  options.max_iterations = 200;
  std::vector<SolverProgress> history;
  const SolverResult r =
      SolvePomdp(tiger, options, [&](const SolverProgress& p) { history.push_back(p); });
  ASSERT_GT(history.size(), 10u);
  for (std::size_t k = 1; k < history.size(); ++k) {
    EXPECT_GE(history[k].lower_bound, history[k - 1].lower_bound);
    EXPECT_LE(history[k].upper_bound, history[k - 1].upper_bound);
    EXPECT_LE(history[k].lower_bound, history[k].upper_bound);
  }
  ExpectLastReportIsTheResult(history, r);
}

Pomdp OnralN2() {
  OnralModelOptions o;
  o.attributes = {"red", "empty"};
  o.costs = Cy101Costs();
  return BuildOnralModel(
      UniformTheta(o.attributes, {"look", "grasp", "lift", "shake", "drop", "push"}, 0.9), o);
}

// `trials` simulated trials of r's policy return at least its lower bound (and at most `upper`
// where given), within 4 standard errors: both the returns and their expectations given the
// histories (the same value, with a fraction of the error: the sharper check). Returns the
// simulation.
SimulationResult ExpectSimulatedReturnWithin(const Pomdp& p, const SolverResult& r,
                                             std::uint64_t seed, std::optional<double> upper = {},
                                             int trials = 10000) {
  SimulationOptions sim;
  sim.num_trials = trials;
  sim.seed = seed;
  const SimulationResult s = Simulate(p, r.policy, sim);
  EXPECT_GE(s.mean_discounted_return, r.lower_bound - 4 * s.standard_error);
  EXPECT_GE(s.mean_expected_return, r.lower_bound - 4 * s.expected_standard_error);
  if (upper) {
    EXPECT_LE(s.mean_discounted_return, *upper + 4 * s.standard_error);
    EXPECT_LE(s.mean_expected_return, *upper + 4 * s.expected_standard_error);
  }
  return s;
}

// A guaranteed lower bound of the value at b0 of r's greedy policy (the action of the best
// vector at each belief), computed exactly: the graph of the beliefs the policy reaches with a
// discounted probability of at least min_mass (equal beliefs merged) is evaluated until it
// settles; the beliefs left out are worth at least min_reward / (1 - gamma) each. Deterministic,
// unlike a simulation, and sharp enough to tell a policy short of its bound by a fraction of a
// point.
double GreedyValueAtLeast(const Pomdp& p, const AlphaVectors& policy, double min_mass = 1e-12) {
  const int S = p.num_states();
  std::vector<char> absorbing(S, 1);
  double min_reward = 0;
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < p.num_actions(); ++a) {
      if (!p.legal(s, a)) continue;
      min_reward = std::min(min_reward, p.reward(s, a));
      const auto& row = p.transitions(a, s);
      if (p.reward(s, a) != 0 || row.size() != 1 || row[0].state != s) absorbing[s] = 0;
    }
  }
  struct Node {
    std::vector<double> belief;
    double mass = 0, reward = 0, value = 0;
    bool expanded = false, over = false;  // over: the belief is on absorbing states only
    std::vector<std::pair<double, int>> children;
  };
  std::vector<Node> nodes;
  std::map<std::vector<long long>, int> index;
  auto find_or_add = [&](const std::vector<double>& b) {
    std::vector<long long> key;
    for (double x : b) key.push_back(std::llround(x * 1e12));
    auto [it, inserted] = index.emplace(key, static_cast<int>(nodes.size()));
    if (inserted) {
      double open = 0;
      for (int s = 0; s < S; ++s) open += absorbing[s] ? 0 : b[s];
      nodes.push_back({b, 0, 0, 0, false, open < 1e-12, {}});
    }
    return it->second;
  };
  find_or_add(p.initial_belief());
  // Expand until every belief left out has less than min_mass: the masses (discounted
  // probabilities of reaching a belief, summed over the ways there) are recomputed over the
  // whole graph each round, since a belief may be reached again after it was expanded.
  for (int round = 0; round < 10000; ++round) {
    for (int sweep = 0; sweep < 100000; ++sweep) {
      std::vector<double> mass(nodes.size(), 0.0);
      mass[0] = 1;
      for (std::size_t id = 0; id < nodes.size(); ++id) {
        for (const auto& [pz, child] : nodes[id].children) {
          if (child != static_cast<int>(id)) mass[child] += p.discount() * pz * mass[id];
        }
      }
      double change = 0;
      for (std::size_t id = 0; id < nodes.size(); ++id)
        change = std::max(change, std::abs(mass[id] - nodes[id].mass));
      for (std::size_t id = 0; id < nodes.size(); ++id) nodes[id].mass = mass[id];
      if (change < 1e-15) break;
    }
    std::vector<int> open;
    for (std::size_t id = 0; id < nodes.size(); ++id) {
      if (!nodes[id].over && !nodes[id].expanded && nodes[id].mass >= min_mass)
        open.push_back(static_cast<int>(id));
    }
    if (open.empty()) break;
    for (int id : open) {
      nodes[id].expanded = true;
      const std::vector<double> b = nodes[id].belief;
      const int a = BestAction(policy, b);
      for (int s = 0; s < S; ++s) nodes[id].reward += b[s] * p.reward(s, a);
      for (int z = 0; z < p.num_observations(); ++z) {
        const double pz = ObservationProbability(p, b, a, z);
        if (pz <= 0) continue;
        const int child = find_or_add(UpdateBelief(p, b, a, z));  // may move `nodes`
        nodes[id].children.push_back({pz, child});
      }
    }
  }
  for (Node& node : nodes) {
    if (!node.expanded && !node.over) node.value = min_reward / (1 - p.discount());
  }
  // Policy evaluation from the worst value up: each sweep's values stay below the policy's.
  for (Node& node : nodes) {
    if (node.expanded) node.value = min_reward / (1 - p.discount());
  }
  for (int sweep = 0; sweep < 100000; ++sweep) {
    double change = 0;
    for (auto it = nodes.rbegin(); it != nodes.rend(); ++it) {
      if (!it->expanded) continue;
      double v = it->reward;
      for (const auto& [pz, child] : it->children) v += p.discount() * pz * nodes[child].value;
      change = std::max(change, v - it->value);
      it->value = v;
    }
    if (change < 1e-12) break;
  }
  return nodes[0].value;
}

TEST(Solver, OnralSimulatedReturnLiesWithinBounds) {
  Pomdp p = OnralN2();
  SolverOptions options = Untimed();
  options.target_gap = 1e-2;
  SolverResult r = SolvePomdp(p, options);
  EXPECT_EQ(r.termination, Termination::kConverged);
  EXPECT_EQ(r.num_groups, 6);  // x0..x4 and term
  const SimulationResult s = ExpectSimulatedReturnWithin(p, r, 3, r.upper_bound);
  // The policy never chooses an illegal action.
  for (const TraceStep& step : s.trials[0].steps) EXPECT_TRUE(p.legal(step.state, step.action));
  // Same seed, same trials.
  SimulationOptions sim;
  sim.num_trials = 10000;
  sim.seed = 3;
  EXPECT_EQ(Simulate(p, r.policy, sim).mean_discounted_return, s.mean_discounted_return);
}

TEST(Solver, FileModelAndSingleGroupAgree) {
  Pomdp p = OnralN2();
  SolverOptions options = Untimed();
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

// N=3 On-RAL model with two behaviors (look, push: x2..x4 are never reached): small enough
// for a long solve in a test.
Pomdp OnralN3Small() {
  OnralModelOptions o;
  o.attributes = {"red", "empty", "heavy"};
  o.costs = Cy101Costs();
  return BuildOnralModel(UniformTheta(o.attributes, {"look", "push"}, 0.95), o);
}

TEST(Solver, FactoredGroupsAreDetectedFromTheModel) {
  SolverOptions options = Untimed();
  options.max_iterations = 1;
  options.tuning.min_factored_dims = 1;
  EXPECT_EQ(SolvePomdp(OnralN3Small(), options).num_factored_groups, 2);  // x0, x1 (reachable)
  // From the file alone too.
  EXPECT_EQ(SolvePomdp(ParsePomdp(FormatPomdp(OnralN2()), "n2.pomdp"), options).num_factored_groups,
            5);
  // Tiger's open actions reset the state: not static, not factored.
  EXPECT_EQ(SolvePomdp(ParsePomdp(kTigerPomdp, "tiger"), options).num_factored_groups, 0);
  // Default sizes: N = 3 keeps the general sawtooth.
  options.tuning.min_factored_dims = SolverOptions::Tuning().min_factored_dims;
  EXPECT_EQ(SolvePomdp(OnralN3Small(), options).num_factored_groups, 0);
  options.tuning.factored_upper_bound = false;
  EXPECT_EQ(SolvePomdp(OnralN3Small(), options).num_factored_groups, 0);
}

TEST(Solver, CorrelatedInitialBeliefIsNotFactored) {
  PomdpSpec spec = OnralN2().spec();
  spec.initial_belief.assign(spec.states.size(), 0.0);
  // y = 00, 10, 01, 11 in x0: a product of P(bit0) = 0.7 and P(bit1) = 0.2 first.
  const double p0 = 0.7, p1 = 0.2;
  spec.initial_belief[0] = (1 - p0) * (1 - p1);
  spec.initial_belief[1] = p0 * (1 - p1);
  spec.initial_belief[2] = (1 - p0) * p1;
  spec.initial_belief[3] = p0 * p1;
  SolverOptions options = Untimed();
  options.max_iterations = 1;
  options.tuning.min_factored_dims = 1;
  EXPECT_EQ(SolvePomdp(Pomdp(spec), options).num_factored_groups, 5);
  spec.initial_belief = std::vector<double>(spec.states.size(), 0.0);
  spec.initial_belief[0] = spec.initial_belief[3] = 0.4;  // correlated bits
  spec.initial_belief[1] = spec.initial_belief[2] = 0.1;
  // x0 is not factored; every other x is reached from x0, so none is.
  EXPECT_EQ(SolvePomdp(Pomdp(spec), options).num_factored_groups, 0);
}

TEST(Solver, FactoredAndGeneralSawtoothAgree) {
  for (const Pomdp& p : {OnralN2(), OnralN3Small()}) {
    SolverOptions options = Untimed();
    options.target_gap = 1e-2;
    options.tuning.min_factored_dims = 1;
    SolverResult factored = SolvePomdp(p, options);
    options.tuning.factored_upper_bound = false;
    SolverResult general = SolvePomdp(p, options);
    EXPECT_GT(factored.num_factored_groups, 0);
    EXPECT_EQ(general.num_factored_groups, 0);
    EXPECT_EQ(factored.termination, Termination::kConverged);
    EXPECT_EQ(general.termination, Termination::kConverged);
    EXPECT_LE(factored.lower_bound, general.upper_bound + 1e-9);
    EXPECT_LE(general.lower_bound, factored.upper_bound + 1e-9);
  }
}

TEST(Solver, EarlyBoundsBracketALongSolve) {
  Pomdp p = OnralN3Small();
  SolverOptions reference_options = Untimed();
  reference_options.target_gap = 1e-4;
  reference_options.tuning.factored_upper_bound = false;
  SolverResult reference = SolvePomdp(p, reference_options);
  ASSERT_EQ(reference.termination, Termination::kConverged);
  for (long iterations : {1, 5, 20}) {
    for (bool skip : {false, true}) {
      SolverOptions options = Untimed();
      options.max_iterations = iterations;
      options.tuning.min_factored_dims = 1;
      options.tuning.skip_self_loops = skip;
      options.tuning.lower_backup_on_descent = !skip;
      SolverResult r = SolvePomdp(p, options);
      EXPECT_EQ(r.num_factored_groups, 2);
      EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9) << iterations;
      EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9) << iterations;
      // The policy achieves its bound (its value at b0 is the lower bound).
      EXPECT_NEAR(PolicyValue(r.policy, p.initial_belief()), r.lower_bound, 1e-6);
    }
  }
}

// A backup that skips the scans of actions its upper bounds rule out finds the same vectors:
// the same bounds while no pruning has run (pruning keeps what was counted as used, which
// differs), and valid bounds after.
TEST(Solver, PrunedBackupActionsKeepTheBounds) {
  Pomdp p = OnralN3Small();
  SolverResult reference = LongSolve(p, 1e-4);
  ASSERT_EQ(reference.termination, Termination::kConverged);
  for (long iterations : {1, 3, 8}) {
    SolverOptions options = Untimed();
    options.max_iterations = iterations;
    options.tuning.prune_backup_actions = false;
    const SolverResult all = SolvePomdp(p, options);
    options.tuning.prune_backup_actions = true;
    const SolverResult pruned = SolvePomdp(p, options);
    EXPECT_EQ(pruned.lower_bound, all.lower_bound) << iterations;
    EXPECT_EQ(pruned.upper_bound, all.upper_bound) << iterations;
  }
  SolverOptions options = Untimed();
  options.max_iterations = 200;
  const SolverResult r = SolvePomdp(p, options);
  EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9);
  EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9);
  EXPECT_NEAR(PolicyValue(r.policy, p.initial_belief()), r.lower_bound, 1e-6);
}

// An N=4 On-RAL model whose Thetas differ by attribute and behavior (diagonals 0.6 + 0.03 *
// ((step * k) % 12) over the 28 pairs k, slightly asymmetric), its options and Theta.
Pomdp N4DistinctThetas(int step, OnralModelOptions* o, onral::learn::ObservationModel* theta) {
  o->attributes = {"red", "empty", "heavy", "soft"};
  o->costs = Cy101Costs();
  int k = 0;
  for (const auto& a : o->attributes) {
    for (const std::string b : {"look", "grasp", "lift", "shake", "drop", "push", "press"}) {
      onral::learn::ObservationModelEntry e;
      e.attribute = a;
      e.behavior = b;
      const double d = 0.6 + 0.03 * ((step * k++) % 12);
      e.tp = 10 * d;
      e.fn = 10 * (1 - d);
      e.tn = 10 * (d - 0.02);
      e.fp = 10 * (1.02 - d);
      theta->entries.push_back(e);
    }
  }
  return BuildOnralModel(*theta, *o);
}

// `iterations` trials (no time limit to speak of) with the pair relaxations of theta: enough
// for pruning and policy graph passes on an N4DistinctThetas() model.
SolverOptions IterationLimited(long iterations, const learn::ObservationModel& theta,
                               const OnralModelOptions& o) {
  SolverOptions options = Untimed();
  options.max_iterations = iterations;
  options.relaxations = BuildOnralRelaxations(theta, o, 2, false);
  return options;
}

// The scan cache only saves work: with it, without it, and with a cache so small that beliefs
// keep taking each other's slots, the same bounds and the same vectors, through trials,
// pruning and policy graph passes (150 trials: passes after 64, 80, 100 and 125).
TEST(Solver, ScanCacheGivesTheSameVectors) {
  OnralModelOptions o;
  onral::learn::ObservationModel theta;
  const Pomdp p = N4DistinctThetas(7, &o, &theta);
  SolverOptions options = IterationLimited(150, theta, o);
  options.tuning.scan_cache_entries = 0;
  const SolverResult reference = SolvePomdp(p, options);
  for (long entries : {8L, 1L << 20}) {
    options.tuning.scan_cache_entries = entries;
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_EQ(r.lower_bound, reference.lower_bound) << entries;
    EXPECT_EQ(r.upper_bound, reference.upper_bound) << entries;
    ASSERT_EQ(r.policy.vectors.size(), reference.policy.vectors.size()) << entries;
    for (std::size_t v = 0; v < r.policy.vectors.size(); ++v) {
      EXPECT_EQ(r.policy.vectors[v].action, reference.policy.vectors[v].action)
          << entries << " " << v;
      EXPECT_EQ(r.policy.vectors[v].values, reference.policy.vectors[v].values)
          << entries << " " << v;
    }
  }
  options.tuning.scan_cache_entries = -1;
  EXPECT_THROW(SolvePomdp(p, options), std::invalid_argument);
}

// Every vector a backup adds drops those it dominates (and is never dominated itself: it beats
// them all at its belief), so without the policy graph's merges no vector of a group is at
// least another one at every state. The test that finds them reads each vector's sum and
// largest entry first; a wrong filter leaves dominated vectors behind.
TEST(Solver, NoVectorDominatesAnotherOfItsGroup) {
  OnralModelOptions o;
  onral::learn::ObservationModel theta;
  const Pomdp p = N4DistinctThetas(5, &o, &theta);
  SolverOptions options = IterationLimited(120, theta, o);
  options.tuning.policy_graph_iteration = 0;
  const SolverResult r = SolvePomdp(p, options);
  // A vector's group: the states where it is above the filler of the others (the smallest entry).
  double fill = 0;
  for (const auto& v : r.policy.vectors)
    fill = std::min(fill, *std::min_element(v.values.begin(), v.values.end()));
  std::map<std::vector<int>, std::vector<const AlphaVector*>> groups;
  for (const auto& v : r.policy.vectors) {
    std::vector<int> support;
    for (std::size_t s = 0; s < v.values.size(); ++s) {
      if (v.values[s] > fill) support.push_back(static_cast<int>(s));
    }
    groups[support].push_back(&v);
  }
  std::size_t largest = 0, pairs = 0;
  for (const auto& [support, vectors] : groups) {
    largest = std::max(largest, vectors.size());
    for (const AlphaVector* v : vectors) {
      for (const AlphaVector* w : vectors) {
        if (v == w) continue;
        bool dominates = true;
        for (int s : support) dominates = dominates && v->values[s] >= w->values[s];
        EXPECT_FALSE(dominates) << "a vector of " << vectors.size() << " dominates another";
        ++pairs;
      }
    }
  }
  EXPECT_GT(largest, 200u);  // enough vectors for the test to mean something
  EXPECT_GT(pairs, 100000u);
}

// Where the returned policy is sure of the answer, it reports it: the vectors of the actions
// that end the episode stay (before, a long solve's pruning had dropped some reports' vectors,
// and at N=5 the policy repeated hold forever at a belief of 1 on one answer).
TEST(Solver, CertainBeliefsAreReported) {
  OnralModelOptions o;
  onral::learn::ObservationModel theta;
  const Pomdp p = N4DistinctThetas(5, &o, &theta);
  SolverOptions options = IterationLimited(150, theta, o);
  const SolverResult r = SolvePomdp(p, options);
  ASSERT_GT(r.num_vectors, 2000);  // a long solve
  int checked = 0;
  for (int s = 0; s < p.num_states(); ++s) {
    const std::string& name = p.state_name(s);
    if (name == "term") continue;
    std::vector<double> certain(p.num_states(), 0.0);
    certain[s] = 1;
    const std::string answer = "report_" + name.substr(name.find('_') + 1);
    EXPECT_EQ(p.action_name(BestAction(r.policy, certain)), answer) << name;
    EXPECT_NEAR(PolicyValue(r.policy, certain), o.report_reward, 1e-6) << name;
    ++checked;
  }
  EXPECT_EQ(checked, 5 * 16);
}

OnralModelOptions N3SmallOptions() {
  OnralModelOptions o;
  o.attributes = {"red", "empty", "heavy"};
  o.costs = Cy101Costs();
  return o;
}

// The decomposition bound is an upper bound: after 1 trial and after convergence it lies
// above a long solve's lower bound (without relaxations) and above the run's own lower bound.
TEST(Solver, DecompositionUpperBoundIsValid) {
  OnralModelOptions n2;
  n2.attributes = {"red", "empty"};
  n2.costs = Cy101Costs();
  const auto theta2 =
      UniformTheta(n2.attributes, {"look", "grasp", "lift", "shake", "drop", "push"}, 0.9);
  OnralModelOptions n3 = N3SmallOptions();
  const auto theta3 = UniformTheta(n3.attributes, {"look", "push"}, 0.95);
  OnralModelOptions n3_shaped = n3;  // rewards depend on y: the relaxation takes their maxima
  n3_shaped.itrs.alpha = 5;
  n3_shaped.itrs.beta = 2;
  struct Case {
    const learn::ObservationModel* theta;
    const OnralModelOptions* options;
    int decomposed_groups;
  };
  for (const Case& c :
       {Case{&theta2, &n2, 5}, Case{&theta3, &n3, 2}, Case{&theta3, &n3_shaped, 2}}) {
    const Pomdp p = BuildOnralModel(*c.theta, *c.options);
    const SolverResult reference = LongSolve(p, 1e-4);
    ASSERT_EQ(reference.termination, Termination::kConverged);
    SolverOptions options = Untimed();
    options.relaxations = BuildOnralRelaxations(*c.theta, *c.options);
    for (long iterations : {1, 5, 0}) {
      options.max_iterations = iterations;
      options.target_gap = 1e-4;
      std::vector<SolverProgress> history;
      const SolverResult r =
          SolvePomdp(p, options, [&](const SolverProgress& s) { history.push_back(s); });
      const int n = static_cast<int>(c.options->attributes.size());
      // Singles, pairs (at N=2 the model's own grid), at N=3 the model's own grid: without an
      // iteration limit computed beside the trials, so maybe not yet attached when they end.
      const int all = n + n * (n - 1) / 2 + (n == 3 ? 1 : 0);
      if (iterations > 0) {
        EXPECT_EQ(r.num_relaxations_used, all);
      } else {
        EXPECT_GE(r.num_relaxations_used, all - 1);
        EXPECT_LE(r.num_relaxations_used, all);
      }
      EXPECT_EQ(r.num_decomposed_groups, c.decomposed_groups);
      EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9) << iterations;
      EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9) << iterations;
      for (const SolverProgress& s : history) EXPECT_LE(s.lower_bound, s.upper_bound);
      if (iterations == 0) {
        EXPECT_EQ(r.termination, Termination::kConverged);
      }
    }
  }
}

// The relaxation's bound alone, before any trial, is tighter than the sawtooth's corners
// (300) and still above the optimum.
TEST(Solver, DecompositionBoundBeforeAnyTrial) {
  const Pomdp p = OnralN2();
  SolverOptions options = Untimed();
  options.max_iterations = 1;
  options.max_depth = 1;  // one backup at b0
  const SolverResult plain = SolvePomdp(p, options);
  OnralModelOptions o;
  o.attributes = {"red", "empty"};
  o.costs = Cy101Costs();
  options.relaxations = BuildOnralRelaxations(
      UniformTheta(o.attributes, {"look", "grasp", "lift", "shake", "drop", "push"}, 0.9), o);
  const SolverResult decomposed = SolvePomdp(p, options);
  options = Untimed();
  options.target_gap = 1e-4;
  const SolverResult reference = SolvePomdp(p, options);
  EXPECT_LT(decomposed.upper_bound, plain.upper_bound - 1);
  EXPECT_GE(decomposed.upper_bound, reference.lower_bound);
}

// Pair relaxations (solved by a child solver with their own single-attribute relaxations)
// tighten the bound where two attributes are still uncertain, and stay above the optimum.
TEST(Solver, PairRelaxationsTightenTheBound) {
  OnralModelOptions o = N3SmallOptions();
  const auto theta = UniformTheta(o.attributes, {"look", "push", "tap"}, 0.85);
  const Pomdp p = BuildOnralModel(theta, o);
  const SolverResult reference =
      LongSolve(p, 1e-3, BuildOnralRelaxations(theta, o));  // its lower bound: alpha vectors
  ASSERT_EQ(reference.termination, Termination::kConverged);
  for (long iterations : {1, 10}) {
    SolverOptions options = Untimed();
    options.max_iterations = iterations;
    options.relaxations = BuildOnralRelaxations(theta, o, 1, false);
    const SolverResult singles = SolvePomdp(p, options);
    options.relaxations = BuildOnralRelaxations(theta, o, 2, false);
    const SolverResult pairs = SolvePomdp(p, options);
    options.relaxations = BuildOnralRelaxations(theta, o);  // and the model itself on a 3-D grid
    const SolverResult all = SolvePomdp(p, options);
    EXPECT_EQ(singles.num_relaxations_used, 3);
    EXPECT_EQ(pairs.num_relaxations_used, 6);
    EXPECT_EQ(all.num_relaxations_used, 7);
    EXPECT_LT(pairs.upper_bound, singles.upper_bound - 0.1) << iterations;
    EXPECT_LT(all.upper_bound, pairs.upper_bound) << iterations;
    EXPECT_GE(pairs.upper_bound, reference.lower_bound - 1e-9) << iterations;
    EXPECT_GE(all.upper_bound, reference.lower_bound - 1e-9) << iterations;
  }
}

// An N=4 On-RAL model of two behaviors, look and push, every diagonal of Theta 0.9; its
// options and Theta.
Pomdp N4LookPush(OnralModelOptions* o, learn::ObservationModel* theta) {
  o->attributes = {"red", "empty", "heavy", "soft"};
  o->costs = Cy101Costs();
  *theta = UniformTheta(o->attributes, {"look", "push"}, 0.9);
  return BuildOnralModel(*theta, *o);
}

// Triples (BuildOnralRelaxations(..., 3), a 3-D grid each) are valid bounds too, and before
// any trial tighter than the pairs: from N=4 the pairs ignore two uncertain bits.
TEST(Solver, TripleRelaxationsAreValid) {
  OnralModelOptions o;
  learn::ObservationModel theta;
  const Pomdp p = N4LookPush(&o, &theta);
  const SolverResult reference = LongSolve(p, 1e-3, BuildOnralRelaxations(theta, o, 2));
  ASSERT_EQ(reference.termination, Termination::kConverged);
  SolverOptions options = Untimed();
  options.relaxations = BuildOnralRelaxations(theta, o, 3, false);
  for (long iterations : {1, 10}) {
    options.max_iterations = iterations;
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_EQ(r.num_relaxations_used, 4 + 6 + 4);
    EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9) << iterations;
    EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9) << iterations;
  }
  options.max_iterations = 1;
  const SolverResult triples = SolvePomdp(p, options);
  options.relaxations = BuildOnralRelaxations(theta, o, 2, false);
  const SolverResult pairs = SolvePomdp(p, options);
  EXPECT_LT(triples.upper_bound, pairs.upper_bound - 0.1);
  // The default adds the model itself on a 4-D grid: tighter still, and valid.
  options.relaxations = BuildOnralRelaxations(theta, o);
  const SolverResult whole = SolvePomdp(p, options);
  EXPECT_EQ(whole.num_relaxations_used, 4 + 6 + 4 + 1);
  EXPECT_LT(whole.upper_bound, triples.upper_bound);
  EXPECT_GE(whole.upper_bound, reference.lower_bound - 1e-9);
}

// Product grids backed up as tensor products along the axes reach the same values as vertex
// by vertex: bounds after one trial agree, with ITRS shaping (rewards over y), Thetas that
// differ per attribute and behavior, pairs, triples and the model's own 4-D grid, and
// relaxations recovered from a written file.
TEST(Solver, TensorAndVertexGridBackupsAgree) {
  OnralModelOptions o;
  o.attributes = {"red", "empty", "heavy", "soft"};
  o.costs = Cy101Costs();
  o.itrs.alpha = 3;
  o.itrs.beta = 1;
  learn::ObservationModel theta;
  double d = 0.6;
  for (const auto& a : o.attributes) {
    for (const char* b : {"look", "grasp", "lift", "hold", "push"}) {
      learn::ObservationModelEntry e;
      e.attribute = a;
      e.behavior = b;
      d = d > 0.9 ? d - 0.33 : d + 0.07;
      e.tp = 10 * d;
      e.fn = 10 * (1 - d);
      e.tn = 10 * (d + 0.02);
      e.fp = 10 * (0.98 - d);
      e.n_labeled = 3;
      theta.entries.push_back(e);
    }
  }
  const Pomdp p = BuildOnralModel(theta, o);
  const Pomdp from_file = ParsePomdp(FormatPomdp(p), "n4.pomdp");
  struct Case {
    const Pomdp* model;
    std::vector<AttributeRelaxation> relaxations;
    int used;
  };
  const Case cases[] = {{&p, BuildOnralRelaxations(theta, o, 2, false), 4 + 6},
                        {&p, BuildOnralRelaxations(theta, o, 3, false), 4 + 6 + 4},
                        {&p, BuildOnralRelaxations(theta, o), 4 + 6 + 4 + 1},
                        {&from_file, RelaxationsFromNames(from_file, 4), 4 + 6 + 4 + 1}};
  for (const Case& c : cases) {
    SolverOptions options = Untimed();
    options.max_iterations = 1;
    options.tuning.pair_grid_points = 30;
    options.tuning.triple_grid_points = 10;
    options.tuning.quad_grid_points = 6;  // the model itself, vertex by vertex: 16 corners a branch
    options.relaxations = c.relaxations;
    const SolverResult tensor = SolvePomdp(*c.model, options);
    options.tuning.tensor_grid_backups = false;
    const SolverResult vertex = SolvePomdp(*c.model, options);
    EXPECT_EQ(tensor.num_relaxations_used, c.used);
    EXPECT_EQ(vertex.num_relaxations_used, c.used);
    EXPECT_NEAR(tensor.upper_bound, vertex.upper_bound, 1e-4);
    EXPECT_NEAR(tensor.lower_bound, vertex.lower_bound, 1e-9);
    // The grids are computed side by side: the same bounds with one thread or three.
    options.tuning.tensor_grid_backups = true;
    for (int threads : {1, 3}) {
      options.threads = threads;
      const SolverResult r = SolvePomdp(*c.model, options);
      EXPECT_EQ(r.upper_bound, tensor.upper_bound) << threads;
      EXPECT_EQ(r.lower_bound, tensor.lower_bound) << threads;
    }
  }
}

// A should_stop that says stop on its `at`-th question in `phase` and counts the questions
// per phase (thread-safe: the solver's workers ask too).
struct StopAt {
  SolverPhase phase;
  long at;
  std::shared_ptr<std::array<std::atomic<long>, 5>> asked =
      std::make_shared<std::array<std::atomic<long>, 5>>();
  bool operator()(SolverPhase p) const {
    const long n = ++(*asked)[static_cast<int>(p)];
    return p == phase && n >= at;
  }
  long Asked(SolverPhase p) const { return (*asked)[static_cast<int>(p)]; }
};

// Many relaxations stopped while their grids are computed (at the 1st, 20th and 200th time
// they ask, on two threads): grids cut short are used as far as they got (a coarser grid) or
// not at all, the solve ends without a trial at the time limit, the controller (N=5) never
// ran, and the upper bound is still above a lower bound of the model.
TEST(Solver, RelaxationsKeepTheTimeLimit) {
  OnralModelOptions o;
  o.attributes = {"red", "empty", "heavy", "soft", "tall"};
  o.costs = Cy101Costs();
  const auto theta = UniformTheta(o.attributes, {"look", "grasp", "lift", "hold", "push"}, 0.8);
  const Pomdp p = BuildOnralModel(theta, o);
  SolverOptions options = Untimed();
  options.max_iterations = 20;
  options.tuning.controller_grid_points = 0;
  const SolverResult plain = SolvePomdp(p, options);  // its lower bound: below V(b0)
  options = Untimed();
  options.threads = 2;
  options.relaxations = BuildOnralRelaxations(theta, o);
  ASSERT_EQ(options.relaxations.size(), 25u);
  for (long at : {1, 20, 200}) {
    const StopAt stop{SolverPhase::kRelaxations, at};
    options.should_stop = stop;
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_EQ(r.termination, Termination::kTimeLimit) << at;
    EXPECT_EQ(r.iterations, 0) << at;
    // Not asked again once it said stop (but the other thread may have asked meanwhile).
    EXPECT_GE(stop.Asked(SolverPhase::kRelaxations), at);
    EXPECT_LE(stop.Asked(SolverPhase::kRelaxations), at + 1);
    EXPECT_EQ(stop.Asked(SolverPhase::kController) + stop.Asked(SolverPhase::kTrials), 0) << at;
    EXPECT_LE(r.num_relaxations_used, 25) << at;
    EXPECT_EQ(r.controller_vectors, 0) << at;
    EXPECT_LE(r.lower_bound, r.upper_bound) << at;
    EXPECT_GE(r.upper_bound, plain.lower_bound - 1e-9) << at;
    EXPECT_NEAR(PolicyValue(r.policy, p.initial_belief()), r.lower_bound, 1e-6) << at;
  }
}

// Under a time limit only, on two threads, the N=4 model's own 4-D grid is computed beside
// the trials and attached when done: stopped 5 trials after it came, the bounds stay valid
// (they bracket a converged solve), only improve, and the grid counts as used. A solve that
// converges first does not wait for it: here the grid's thread is held (its should_stop
// answers only once the trials reached the gap) so that it cannot be done before.
TEST(Solver, FourBitGridBesideTheTrials) {
  OnralModelOptions o;
  learn::ObservationModel theta;
  const Pomdp p = N4LookPush(&o, &theta);
  const SolverResult reference = LongSolve(p, 1e-3, BuildOnralRelaxations(theta, o, 3, false));
  ASSERT_EQ(reference.termination, Termination::kConverged);
  SolverOptions options = Untimed();
  options.threads = 2;
  options.target_gap = 0;  // to the stop
  options.tuning.quad_grid_points = 10;
  options.relaxations = BuildOnralRelaxations(theta, o);
  std::vector<SolverProgress> history;
  std::atomic<long> trials_with_grid{0};
  options.should_stop = [&](SolverPhase phase) {
    return phase == SolverPhase::kTrials && trials_with_grid >= 5;
  };
  const SolverResult r = SolvePomdp(p, options, [&](const SolverProgress& s) {
    history.push_back(s);
    if (s.num_relaxations_used == 4 + 6 + 4 + 1) ++trials_with_grid;
  });
  EXPECT_EQ(r.termination, Termination::kTimeLimit);
  EXPECT_EQ(r.num_relaxations_used, 4 + 6 + 4 + 1);
  EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9);
  EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9);
  ASSERT_FALSE(history.empty());
  EXPECT_GE(history.front().num_relaxations_used, 4 + 6 + 4);
  for (std::size_t k = 1; k < history.size(); ++k) {
    EXPECT_LE(history[k].upper_bound, history[k - 1].upper_bound);
    EXPECT_GE(history[k].lower_bound, history[k - 1].lower_bound);
  }
  ExpectLastReportIsTheResult(history, r);
  options.target_gap = 5e-2;
  options.tuning.quad_grid_points = 40;
  std::atomic<bool> trials_started{false}, converged{false};
  options.should_stop = [&](SolverPhase phase) {
    if (phase == SolverPhase::kTrials) trials_started = true;
    // The grid beside the trials (the other grids are done before the first trial) waits.
    if (phase == SolverPhase::kRelaxations && trials_started) {
      const auto give_up =
          std::chrono::steady_clock::now() + std::chrono::minutes(10);  // a failure, not a hang
      while (!converged && std::chrono::steady_clock::now() < give_up) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    return false;
  };
  const SolverResult early = SolvePomdp(p, options, [&](const SolverProgress& s) {
    if (s.gap <= 5e-2) converged = true;
  });
  EXPECT_EQ(early.termination, Termination::kConverged);
  EXPECT_EQ(early.num_relaxations_used, 4 + 6 + 4);
  EXPECT_GE(early.upper_bound, reference.lower_bound - 1e-9);
  EXPECT_LE(early.lower_bound, reference.upper_bound + 1e-9);
}

TEST(Solver, InvalidRelaxationsAreIgnored) {
  OnralModelOptions o = N3SmallOptions();
  const auto theta = UniformTheta(o.attributes, {"look", "push"}, 0.95);
  const Pomdp p = BuildOnralModel(theta, o);
  SolverOptions options = Untimed();
  options.max_iterations = 2;
  // A relaxation paying less for a right report does not dominate the model's rewards.
  OnralModelOptions cheaper = o;
  cheaper.report_reward = 200;
  auto lower_reward = BuildOnralRelaxations(theta, o);
  lower_reward[0].pomdp = BuildOnralRelaxations(theta, cheaper)[0].pomdp;
  // A relaxation whose Theta differs from the model's does not project O.
  auto other_theta = BuildOnralRelaxations(UniformTheta(o.attributes, {"look", "push"}, 0.8), o);
  // Wrong map sizes (the Tiger's relaxation for an On-RAL model).
  auto wrong_maps = BuildOnralRelaxations(theta, o);
  wrong_maps[0].state_map.pop_back();
  // Bit of the wrong attribute.
  auto swapped = BuildOnralRelaxations(theta, o);
  std::swap(swapped[0].state_map, swapped[1].state_map);
  for (const auto* relaxations : {&lower_reward, &other_theta, &wrong_maps, &swapped}) {
    options.relaxations = {(*relaxations)[0]};
    EXPECT_EQ(SolvePomdp(p, options).num_relaxations_used, 0);
  }
  options.relaxations = {BuildOnralRelaxations(theta, o)[0]};
  EXPECT_EQ(SolvePomdp(p, options).num_relaxations_used, 1);
  // Pairs (relaxations 3..5: {0,1}, {0,2}, {1,2}): the pair of the wrong attributes, and a pair
  // with a cheaper report, are ignored; a right pair alone is used.
  auto pairs = BuildOnralRelaxations(theta, o, 2, false);
  ASSERT_EQ(pairs.size(), 6u);
  auto swapped_pair = pairs[3];
  swapped_pair.state_map = pairs[4].state_map;
  auto cheaper_pair = pairs[3];
  cheaper_pair.pomdp = BuildOnralRelaxations(theta, cheaper)[3].pomdp;
  for (const auto& r : {swapped_pair, cheaper_pair}) {
    options.relaxations = {r};
    EXPECT_EQ(SolvePomdp(p, options).num_relaxations_used, 0);
  }
  options.relaxations = {pairs[5]};
  EXPECT_EQ(SolvePomdp(p, options).num_relaxations_used, 1);
  // Tiger: no product group, the relaxation is not used and Tiger's bounds are unchanged.
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  SolverOptions tiger_options = Untimed();
  tiger_options.max_iterations = 30;
  const SolverResult plain = SolvePomdp(tiger, tiger_options);
  tiger_options.relaxations = options.relaxations;
  const SolverResult with = SolvePomdp(tiger, tiger_options);
  EXPECT_EQ(with.num_relaxations_used, 0);
  EXPECT_EQ(with.lower_bound, plain.lower_bound);
  EXPECT_EQ(with.upper_bound, plain.upper_bound);
}

// The N=3 model of look, grasp, lift, hold and push at diagonal 0.8 and its solve to 2e-3
// with its relaxations: computed once, the reference of the tests below.
struct N3HoldCase {
  Pomdp pomdp;
  SolverResult reference;
};
const N3HoldCase& N3Hold() {
  static const N3HoldCase c = [] {
    OnralModelOptions o;
    o.attributes = {"red", "empty", "heavy"};
    o.costs = Cy101Costs();
    const auto theta = UniformTheta(o.attributes, {"look", "grasp", "lift", "hold", "push"}, 0.8);
    Pomdp p = BuildOnralModel(theta, o);
    SolverResult reference = LongSolve(p, 2e-3, BuildOnralRelaxations(theta, o));
    return N3HoldCase{std::move(p), std::move(reference)};
  }();
  return c;
}

// The same lower bound and vectors as r with one thread and with three.
void ExpectSameOnThreads(const Pomdp& p, SolverOptions options, const SolverResult& r) {
  for (int threads : {1, 3}) {
    options.threads = threads;
    const SolverResult other = SolvePomdp(p, options);
    EXPECT_EQ(other.lower_bound, r.lower_bound) << threads;
    EXPECT_EQ(other.num_vectors, r.num_vectors) << threads;
  }
}

// The policy graph (SolverOptions::tuning.policy_graph_iteration) only adds valid vectors: after
// the same trials the lower bound is higher than without it, below a long solve's upper bound,
// achieved by the returned policy at b0, and the simulated return of that policy is at least
// the lower bound (within sampling error).
TEST(Solver, PolicyGraphRaisesTheLowerBoundValidly) {
  const Pomdp& p = N3Hold().pomdp;
  const SolverResult& reference = N3Hold().reference;
  ASSERT_EQ(reference.termination, Termination::kConverged);
  SolverOptions options = Untimed();
  options.max_iterations = 4;
  options.tuning.policy_graph_iteration = 0;
  SolverResult plain = SolvePomdp(p, options);
  options.tuning.policy_graph_iteration = 4;       // after the 4th trial, the last
  options.tuning.policy_graph_lookahead_mass = 2;  // never
  const SolverResult best_vectors_only = SolvePomdp(p, options);
  options.tuning.policy_graph_lookahead_mass = 0;  // at every node
  const SolverResult everywhere = SolvePomdp(p, options);
  options.tuning.policy_graph_lookahead_mass = SolverOptions::Tuning().policy_graph_lookahead_mass;
  SolverResult graph = SolvePomdp(p, options);
  EXPECT_GT(graph.lower_bound, plain.lower_bound + 1.0);
  // One pass over the same vectors: a second plan per node can only raise the bound.
  EXPECT_GE(graph.lower_bound, best_vectors_only.lower_bound - 1e-9);
  EXPECT_GE(everywhere.lower_bound, best_vectors_only.lower_bound - 1e-9);
  EXPECT_LE(everywhere.lower_bound, reference.upper_bound + 1e-9);
  EXPECT_NEAR(PolicyValue(everywhere.policy, p.initial_belief()), everywhere.lower_bound, 1e-6);
  EXPECT_LE(graph.lower_bound, reference.upper_bound + 1e-9);
  EXPECT_NEAR(PolicyValue(graph.policy, p.initial_belief()), graph.lower_bound, 1e-6);
  ExpectSimulatedReturnWithin(p, graph, 5, reference.upper_bound);
  // The graph's scans run side by side: the same policy with one thread or three.
  ExpectSameOnThreads(p, options, graph);
}

// A graph pass that started after trial 100 (the last: passes start after 64, 80, 100) is
// merged after it and raises the lower bound: the callback hears of that too.
TEST(Solver, LastReportIsTheResult) {
  const Pomdp& p = N3Hold().pomdp;
  SolverOptions options = Untimed();
  options.max_iterations = 100;
  options.target_gap = 1e-9;
  std::vector<SolverProgress> history;
  const SolverResult r =
      SolvePomdp(p, options, [&](const SolverProgress& s) { history.push_back(s); });
  ASSERT_EQ(r.iterations, 100);
  ASSERT_EQ(history.size(), 101u);  // one per trial, then the last pass's merge
  EXPECT_GT(history.back().lower_bound, history[99].lower_bound);
  ExpectLastReportIsTheResult(history, r);
}

// Under a time limit only, on two threads, the policy graph runs beside the trials and is
// merged when a pass is done: stopped after 40 trials (a pass may be running: it is cut
// short), the bounds stay valid, the graph ran (it asked should_stop), and the returned
// policy is worth its lower bound.
TEST(Solver, PolicyGraphBesideTheTrialsKeepsValidBounds) {
  const Pomdp& p = N3Hold().pomdp;
  const SolverResult& reference = N3Hold().reference;
  ASSERT_EQ(reference.termination, Termination::kConverged);
  SolverOptions options = Untimed();
  options.threads = 2;
  options.target_gap = 1e-6;  // not reached: the stop ends it
  options.tuning.policy_graph_iteration = 8;
  std::atomic<long> trials{0}, graph_asked{0};
  options.should_stop = [&](SolverPhase phase) {
    if (phase == SolverPhase::kPolicyGraph) ++graph_asked;
    return phase == SolverPhase::kTrials && trials >= 40 && graph_asked > 0;
  };
  SolverResult r = SolvePomdp(p, options, [&](const SolverProgress&) { ++trials; });
  EXPECT_EQ(r.termination, Termination::kTimeLimit);
  EXPECT_GE(r.iterations, 40);
  EXPECT_GT(graph_asked, 0);
  EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9);
  EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9);
  EXPECT_NEAR(PolicyValue(r.policy, p.initial_belief()), r.lower_bound, 1e-6);
  // Where it stopped depends on the machine: the policy's exact value, not a sample of it.
  EXPECT_GE(GreedyValueAtLeast(p, r.policy), r.lower_bound - 1e-4);
}

// One thread, the trials by count: the pass that starts after trial 8 runs after the 9th
// (the last) and is cut short at its k-th question to should_stop, for k over its whole length
// (the deterministic form of the stop above). Wherever it is cut, the returned policy is worth
// its lower bound: a pass that had added its root's vector before those of the nodes below it
// left the policy 16 points short of its bound.
TEST(Solver, PolicyGraphCutShortKeepsThePolicyWorthItsBound) {
  const Pomdp& p = N3Hold().pomdp;
  SolverOptions options = Untimed();
  options.threads = 1;
  options.target_gap = 1e-6;
  options.max_iterations = 9;
  options.tuning.policy_graph_iteration = 8;
  options.tuning.policy_graph_growth = 2;  // the next pass would start after trial 16
  long asked = 0, stop_at = std::numeric_limits<long>::max();
  options.should_stop = [&](SolverPhase phase) {
    if (phase == SolverPhase::kPolicyGraph) ++asked;
    return asked >= stop_at;
  };
  const SolverResult whole = SolvePomdp(p, options);
  const long questions = asked;
  ASSERT_GT(questions, 100);
  EXPECT_GE(GreedyValueAtLeast(p, whole.policy), whole.lower_bound - 1e-4);
  // Every few questions over the pass, every second one over its last hundred (the vectors
  // are added at its end).
  for (stop_at = 1; stop_at <= questions;
       stop_at += stop_at < questions - 100 ? questions / 20 : 2) {
    asked = 0;
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_GE(GreedyValueAtLeast(p, r.policy), r.lower_bound - 1e-4)
        << "cut at question " << stop_at;
  }
}

// Trials by count on one thread, graph passes after trials 8, 12, 18, 27 (each merged at the
// next), cut in the pass after trial 27: the vectors that no backup chose since the last prune
// may be the plans behind the root's vector (some of them the graph's), and dropping them had
// left the returned policy 0.65 below its lower bound. Vectors now go only when dominated.
TEST(Solver, PrunedVectorsKeepThePolicyWorthItsBound) {
  const Pomdp& p = N3Hold().pomdp;
  SolverOptions options = Untimed();
  options.threads = 1;
  options.target_gap = 1e-6;
  options.max_iterations = 40;
  options.tuning.policy_graph_iteration = 8;
  options.tuning.policy_graph_growth = 1.5;
  for (long stop_at : {0L, 2500L}) {
    long asked = 0;
    options.should_stop = [&](SolverPhase phase) {
      if (phase == SolverPhase::kPolicyGraph) ++asked;
      return stop_at > 0 && asked >= stop_at;
    };
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_GE(GreedyValueAtLeast(p, r.policy), r.lower_bound - 1e-4) << stop_at;
  }
}

// The controller's vectors (SolverOptions::tuning.controller_grid_points, on here from 3 bits) are
// plans: after one trial the lower bound is far above the trial's alone, below a long
// solve's upper bound, achieved by the returned policy at b0 and by its simulated return
// (within sampling error); the same with one thread or three; off below controller_min_dims.
TEST(Solver, ControllerLowerBoundIsValid) {
  const Pomdp& p = N3Hold().pomdp;
  const SolverResult& reference = N3Hold().reference;
  ASSERT_EQ(reference.termination, Termination::kConverged);
  SolverOptions options = Untimed();
  options.max_iterations = 1;
  options.tuning.policy_graph_iteration = 0;
  const SolverResult plain = SolvePomdp(p, options);  // N=3: below the default controller_min_dims
  options.tuning.controller_grid_points = 0;
  const SolverResult off = SolvePomdp(p, options);
  EXPECT_EQ(plain.lower_bound, off.lower_bound);
  EXPECT_EQ(plain.num_vectors, off.num_vectors);
  options.tuning.controller_grid_points = SolverOptions::Tuning().controller_grid_points;
  options.tuning.controller_min_dims = 3;
  const SolverResult controller = SolvePomdp(p, options);
  EXPECT_GT(controller.lower_bound, plain.lower_bound + 10);
  EXPECT_GT(controller.num_vectors, plain.num_vectors + 100);
  EXPECT_GT(controller.controller_vectors, 100);
  EXPECT_EQ(plain.controller_vectors, 0);
  EXPECT_LE(controller.lower_bound, reference.upper_bound + 1e-9);
  EXPECT_GT(controller.lower_bound, reference.lower_bound - 0.05 * std::abs(reference.lower_bound));
  EXPECT_NEAR(PolicyValue(controller.policy, p.initial_belief()), controller.lower_bound, 1e-6);
  ExpectSimulatedReturnWithin(p, controller, 11, reference.upper_bound);
  ExpectSameOnThreads(p, options, controller);
  // Finer and coarser grids are valid too.
  for (int points : {5, 15}) {
    options.tuning.controller_grid_points = points;
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9) << points;
    EXPECT_GT(r.lower_bound, plain.lower_bound) << points;
  }
}

// With the controller's vectors in, the policy graph snaps its beliefs to a log-odds lattice and
// goes deeper (policy_graph_quantum, policy_graph_controller_mass): its plans are still exact,
// so the bound stays valid, and the same on any thread count.
TEST(Solver, QuantizedPolicyGraphIsValid) {
  const Pomdp& p = N3Hold().pomdp;
  const SolverResult& reference = N3Hold().reference;
  SolverOptions options = Untimed();
  options.max_iterations = 100;  // graph passes from trial 64
  options.tuning.controller_min_dims = 3;
  options.tuning.policy_graph_quantum = 0;
  const SolverResult exact = SolvePomdp(p, options);
  options.tuning.policy_graph_quantum = SolverOptions::Tuning().policy_graph_quantum;
  const SolverResult snapped = SolvePomdp(p, options);
  ASSERT_GT(snapped.controller_vectors, 100);
  // The snapping changes the graph (else this test would not check it).
  EXPECT_TRUE(snapped.lower_bound != exact.lower_bound || snapped.num_vectors != exact.num_vectors);
  for (const SolverResult* r : {&exact, &snapped}) {
    EXPECT_LE(r->lower_bound, reference.upper_bound + 1e-9);
    EXPECT_NEAR(PolicyValue(r->policy, p.initial_belief()), r->lower_bound, 1e-6);
  }
  ExpectSimulatedReturnWithin(p, snapped, 12);
  ExpectSameOnThreads(p, options, snapped);
}

// Under a time limit only (on one thread: the controller asks should_stop in the same order
// every time), a controller that settled (its last whole sweep rose by less than 1e-4 *
// scale) keeps its vectors when the limit cuts its last sweep short; one stopped before its
// first sweep is dropped. The first solve runs the controller to its end and counts its
// questions; the others stop at its last one and at its first.
TEST(Solver, ControllerCutShortAfterSettlingIsKept) {
  const Pomdp& p = N3Hold().pomdp;
  const SolverResult& reference = N3Hold().reference;
  SolverOptions options = Untimed();
  options.tuning.controller_min_dims = 3;
  options.threads = 1;
  options.target_gap = 1e-9;
  const StopAt after{SolverPhase::kTrials, 1};  // the controller to its end, then no trial
  options.should_stop = after;
  const SolverResult whole = SolvePomdp(p, options);
  const long asked = after.Asked(SolverPhase::kController);
  ASSERT_GT(asked, 64);
  EXPECT_GT(whole.controller_vectors, 100);
  const StopAt last{SolverPhase::kController, asked};
  options.should_stop = last;
  const SolverResult cut = SolvePomdp(p, options);
  EXPECT_EQ(last.Asked(SolverPhase::kController), asked);
  EXPECT_EQ(cut.termination, Termination::kTimeLimit);
  EXPECT_GT(cut.controller_vectors, 100);
  const StopAt first{SolverPhase::kController, 1};
  options.should_stop = first;
  const SolverResult dropped = SolvePomdp(p, options);
  EXPECT_EQ(dropped.controller_vectors, 0);
  for (const SolverResult* r : {&whole, &cut, &dropped}) {
    EXPECT_EQ(r->iterations, 0);
    EXPECT_LE(r->lower_bound, reference.upper_bound + 1e-9);
    EXPECT_GE(r->upper_bound, reference.lower_bound - 1e-9);
    EXPECT_NEAR(PolicyValue(r->policy, p.initial_belief()), r->lower_bound, 1e-6);
  }
  EXPECT_GT(cut.lower_bound, dropped.lower_bound + 10);
}

// 2 states and `num_actions` actions of which none dominates another: action a pays sin(t)
// in state 0 and cos(t) in state 1, t = (pi / 2) a / (num_actions - 1), keeps the state and
// observes nothing (two observations of probability 1/2), so the belief never moves and
// V(b0) = max_a b0 . R(., a) / (1 - discount), returned in *value.
Pomdp ManyActions(int num_actions, double* value) {
  PomdpSpec spec;
  spec.states = {"s0", "s1"};
  spec.observations = {"z0", "z1"};
  spec.discount = 0.95;
  spec.initial_belief = {0.3, 0.7};
  *value = -1e300;
  for (int a = 0; a < num_actions; ++a) {
    const double t = 1.5707963267948966 * a / (num_actions - 1);
    spec.actions.push_back(std::to_string(a));
    spec.transitions.push_back({{{0, 1.0}}, {{1, 1.0}}});
    spec.observation_probabilities.push_back({0.5, 0.5, 0.5, 0.5});
    spec.rewards.push_back({std::sin(t), std::cos(t)});
    *value = std::max(*value, (0.3 * std::sin(t) + 0.7 * std::cos(t)) / (1 - spec.discount));
  }
  return Pomdp(std::move(spec));
}

// A model of 100000 actions keeps the time limit through its setup (whose fast informed bound
// alone is quadratic in the actions). Stopped at the setup's 1st, 10th and 1000th check, the
// solve ends there without a trial at the time limit, with bounds around V(b0) and a policy
// worth its lower bound; with a time limit of 1 s it ends at the limit too. Its time is bounded
// by that of building the model (20 times, plus 2 s: neither a slower machine nor sanitizers
// matter, and a setup that ignores the limit takes minutes).
TEST(Solver, ManyActionsKeepTheTimeLimit) {
  const auto begin = std::chrono::steady_clock::now();
  double value = 0;
  const Pomdp p = ManyActions(100000, &value);
  const double build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const double bound = 20 * build_seconds + 2;
  SolverOptions options = Untimed();
  options.threads = 1;
  for (long at : {1, 10, 1000}) {
    const StopAt stop{SolverPhase::kSetup, at};
    options.should_stop = stop;
    const SolverResult r = SolvePomdp(p, options);
    EXPECT_EQ(stop.Asked(SolverPhase::kSetup), at);
    EXPECT_EQ(r.termination, Termination::kTimeLimit) << at;
    EXPECT_EQ(r.iterations, 0) << at;
    EXPECT_LE(r.lower_bound, value + 1e-9) << at;
    EXPECT_GE(r.upper_bound, value - 1e-9) << at;
    EXPECT_GE(r.lower_bound, -1 / (1 - p.discount()) - 1e-9)
        << at;  // the worst reward forever, at least
    EXPECT_NEAR(PolicyValue(r.policy, p.initial_belief()), r.lower_bound, 1e-9) << at;
    EXPECT_LT(r.seconds, bound) << at;
  }
  options = SolverOptions();
  options.max_seconds = 1;
  const SolverResult r = SolvePomdp(p, options);
  EXPECT_EQ(r.termination, Termination::kTimeLimit);
  EXPECT_LE(r.lower_bound, value + 1e-9);
  EXPECT_GE(r.upper_bound, value - 1e-9);
  EXPECT_LT(r.seconds, 1 + bound);
}

// Every phase asks should_stop: setup, the relaxations' grids, the controller, the trials and
// the policy graph (N=3 with its relaxations and the controller on, graph passes from trial 8,
// stopped after 30 trials).
TEST(Solver, EveryPhaseAsksShouldStop) {
  const Pomdp& p = N3Hold().pomdp;
  const SolverResult& reference = N3Hold().reference;
  OnralModelOptions o;
  o.attributes = {"red", "empty", "heavy"};
  o.costs = Cy101Costs();
  SolverOptions options = Untimed();
  options.relaxations = BuildOnralRelaxations(
      UniformTheta(o.attributes, {"look", "grasp", "lift", "hold", "push"}, 0.8), o);
  options.tuning.controller_min_dims = 3;
  options.tuning.policy_graph_iteration = 8;
  options.target_gap = 1e-9;
  options.threads = 1;  // graph passes between the trials
  const StopAt count{SolverPhase::kTrials, std::numeric_limits<long>::max()};  // counts only
  long trials = 0;
  options.should_stop = [&](SolverPhase phase) {
    return count(phase) || (phase == SolverPhase::kTrials && trials >= 30);
  };
  const SolverResult r = SolvePomdp(p, options, [&](const SolverProgress&) { ++trials; });
  for (SolverPhase phase :
       {SolverPhase::kSetup, SolverPhase::kRelaxations, SolverPhase::kController,
        SolverPhase::kTrials, SolverPhase::kPolicyGraph}) {
    EXPECT_GT(count.Asked(phase), 0) << SolverPhaseName(phase);
  }
  EXPECT_EQ(r.termination, Termination::kTimeLimit);
  EXPECT_EQ(r.iterations, 30);
  EXPECT_LE(r.lower_bound, reference.upper_bound + 1e-9);
  EXPECT_GE(r.upper_bound, reference.lower_bound - 1e-9);
}

TEST(Solver, OptionsValidateThemselves) {
  SolverOptions options = Untimed();
  options.max_seconds = 0;
  Pomdp tiger = ParsePomdp(kTigerPomdp, "tiger");
  try {
    SolvePomdp(tiger, options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SolverOptions::max_seconds must be > 0");
  }
  // A tuning field is named as a caller spells it.
  options = Untimed();
  options.tuning.pair_grid_points = 1;
  try {
    SolvePomdp(tiger, options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SolverOptions::tuning.pair_grid_points must be >= 2");
  }
  // Each bad field is rejected with an error naming it.
  auto rejects = [&](const char* field, auto set) {
    SolverOptions bad;
    set(bad);
    try {
      SolvePomdp(tiger, bad);
      ADD_FAILURE() << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  rejects("tuning.min_factored_dims", [](SolverOptions& o) { o.tuning.min_factored_dims = 0; });
  rejects("tuning.max_factored_dims",
          [](SolverOptions& o) { o.tuning.min_factored_dims = 4, o.tuning.max_factored_dims = 3; });
  rejects("tuning.product_grid_range", [](SolverOptions& o) { o.tuning.product_grid_range = 0; });
  rejects("tuning.pair_grid_points", [](SolverOptions& o) { o.tuning.pair_grid_points = 1; });
  rejects("tuning.triple_grid_points", [](SolverOptions& o) { o.tuning.triple_grid_points = 1; });
  rejects("tuning.quad_grid_points", [](SolverOptions& o) { o.tuning.quad_grid_points = 1; });
  rejects("tuning.lower_trial_period", [](SolverOptions& o) { o.tuning.lower_trial_period = -1; });
  rejects("tuning.policy_graph_growth",
          [](SolverOptions& o) { o.tuning.policy_graph_growth = 0.5; });
  rejects("tuning.policy_graph_mass", [](SolverOptions& o) { o.tuning.policy_graph_mass = 0; });
  rejects("tuning.policy_graph_max_nodes",
          [](SolverOptions& o) { o.tuning.policy_graph_max_nodes = 0; });
  rejects("threads", [](SolverOptions& o) { o.threads = -1; });
  rejects("tuning.policy_graph_lookahead_mass",
          [](SolverOptions& o) { o.tuning.policy_graph_lookahead_mass = -1; });
  rejects("tuning.policy_graph_quantum",
          [](SolverOptions& o) { o.tuning.policy_graph_quantum = -0.5; });
  rejects("tuning.policy_graph_controller_mass",
          [](SolverOptions& o) { o.tuning.policy_graph_controller_mass = 0; });
  rejects("tuning.controller_grid_points",
          [](SolverOptions& o) { o.tuning.controller_grid_points = 8; });
  rejects("tuning.controller_grid_points",
          [](SolverOptions& o) { o.tuning.controller_grid_points = 1; });
  rejects("tuning.controller_spacing", [](SolverOptions& o) { o.tuning.controller_spacing = 0; });
  rejects("tuning.controller_min_dims", [](SolverOptions& o) { o.tuning.controller_min_dims = 0; });
  rejects("tuning.controller_seconds_fraction",
          [](SolverOptions& o) { o.tuning.controller_seconds_fraction = 0; });
  rejects("tuning.controller_export_mass",
          [](SolverOptions& o) { o.tuning.controller_export_mass = 2; });
  rejects("tuning.controller_max_vectors",
          [](SolverOptions& o) { o.tuning.controller_max_vectors = 0; });
}

}  // namespace
}  // namespace onral::plan
