// plan_solver_bench: the solver on On-RAL models with N = 1..5 queried attributes (Theta
// diagonals drawn with a fixed seed in [0.55, 0.95], CY101 costs, rewards +-300), each next
// to the previous algorithm (the same without triple relaxations) in the same run;
// a harder N=2 model (every diagonal 0.75) and N=3 model (the N=5 model's last three
// attributes); the fully observable split against one belief
// over all states; the parse time of the N=5 .pomdp file; and how far past a 1 s time limit
// a solve of a 2-state, 100000-action model stops (every phase, setup included, keeps it).
// Environment: ONRAL_BENCH_MAX_N (default 5), ONRAL_BENCH_CAP seconds (default 60),
// ONRAL_BENCH_BASELINE=0 skips the previous-algorithm runs, ONRAL_BENCH_ONLY=N runs that N only,
// ONRAL_BENCH_SIMULATE=T also simulates T trials of each returned policy (seed 1) and prints
// its mean discounted return: where V(b0) lies above the lower bound (V >= that mean, up to
// its standard error).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_models.h"
#include "plan/cassandra_format.h"
#include "plan/onral_model.h"
#include "plan/simulator.h"
#include "plan/solver.h"

namespace {

using namespace onral;
using namespace onral::plan;

using Model = bench::BenchModel;

// The bench's models; ONRAL_BENCH_SUBSET: the largest relaxation (default 3: triples).
Model MakeModel(int n, std::uint64_t seed, double fixed_diagonal = 0, int skip = 0) {
  const char* subset = std::getenv("ONRAL_BENCH_SUBSET");
  return bench::MakeBenchModel(n, seed, fixed_diagonal, skip, subset ? std::atoi(subset) : 3);
}

struct Run {
  double seconds_to_1e2 = -1, seconds_to_1e3 = -1;  // -1: not reached within the cap
  SolverResult result;
};

// The solver before the triple relaxations: singles and pairs only (no grid of the whole
// model at N = 2, 3), their grids backed up vertex by vertex on one thread.
SolverOptions Previous(SolverOptions options, const Model& model) {
  options.relaxations = model.pairs;
  options.tuning.tensor_grid_backups = false;
  options.threads = 1;
  return options;
}

Run Solve(const Model& model, double target, double cap, bool exploit, bool previous = false) {
  const Pomdp& pomdp = model.pomdp;
  SolverOptions options;
  options.relaxations = model.relaxations;
  options.target_gap = target;
  options.max_seconds = cap;
  options.exploit_observable = exploit;
  if (previous) options = Previous(options, model);
  Run run;
  run.result = SolvePomdp(pomdp, options, [&](const SolverProgress& p) {
    if (run.seconds_to_1e2 < 0 && p.gap <= 1e-2) run.seconds_to_1e2 = p.seconds;
    if (run.seconds_to_1e3 < 0 && p.gap <= 1e-3) run.seconds_to_1e3 = p.seconds;
  });
  return run;
}

std::string Seconds(double s, double cap) {
  if (s < 0) return ">" + std::to_string(static_cast<int>(cap));
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3f", s);
  return buffer;
}

void PrintRow(const char* name, const Pomdp& pomdp, const char* n, const Run& run, double cap) {
  const SolverResult& r = run.result;
  std::printf("%-5s %2s %6d %7d %4d %10s %10s %12.4f %12.4f %10.2e %8d %10d %8ld %10d\n", name, n,
              pomdp.num_states(), pomdp.num_actions(), pomdp.num_observations(),
              Seconds(run.seconds_to_1e2, cap).c_str(), Seconds(run.seconds_to_1e3, cap).c_str(),
              r.lower_bound, r.upper_bound, r.gap, r.num_vectors, r.num_belief_points, r.iterations,
              r.num_decomposed_groups);
  if (const char* trials = std::getenv("ONRAL_BENCH_SIMULATE")) {
    SimulationOptions sim;
    sim.num_trials = std::atoi(trials);
    SimulationResult s = Simulate(pomdp, r.policy, sim);
    std::printf(
        "      N=%s: the returned policy's simulated return %.3f +- %.3f, expected given the "
        "histories %.3f +- %.3f "
        "(%d trials, %d at the step limit)\n",
        n, s.mean_discounted_return, s.standard_error, s.mean_expected_return,
        s.expected_standard_error, sim.num_trials, s.trials_at_step_limit);
  }
  std::fflush(stdout);
}

// The bench models N = 1..max_n (or N = only), then the harder 2h and 3h; each beside the
// previous algorithm unless `baseline` is false.
void BenchModels(int max_n, int only, double cap, bool baseline) {
  std::printf(
      "On-RAL models, seed 7, target 1e-3 relative to |V(b0)|, cap %.0f s per run; 'prev' rows:\n"
      "the previous algorithm in the same run\n",
      cap);
  std::printf("%-5s %2s %6s %7s %4s %10s %10s %12s %12s %10s %8s %10s %8s %10s\n", "run", "N",
              "states", "actions", "obs", "t(1e-2) s", "t(1e-3) s", "lower", "upper", "gap",
              "vectors", "points", "trials", "decomposed");
  for (int n = 1; n <= max_n; ++n) {
    if (only > 0 && n != only) continue;
    Model model = MakeModel(n, 7);
    const std::string label = std::to_string(n);
    PrintRow("new", model.pomdp, label.c_str(), Solve(model, 1e-3, cap, true), cap);
    if (baseline) {
      PrintRow("prev", model.pomdp, label.c_str(), Solve(model, 1e-3, cap, true, true), cap);
    }
  }
  if (only > 0) return;
  Model hard = MakeModel(2, 7, 0.75);
  PrintRow("new", hard.pomdp, "2h", Solve(hard, 1e-3, cap, true), cap);
  if (baseline) PrintRow("prev", hard.pomdp, "2h", Solve(hard, 1e-3, cap, true, true), cap);
  // The N=5 model's attributes 2, 3, 4 (its best behaviors for them 0.82, 0.91, 0.94, the
  // cheap look 0.80, 0.75, 0.61): long policies, the hardest of its triples.
  Model hard3 = MakeModel(3, 7, 0, 2);
  PrintRow("new", hard3.pomdp, "3h", Solve(hard3, 1e-3, cap, true), cap);
  if (baseline) PrintRow("prev", hard3.pomdp, "3h", Solve(hard3, 1e-3, cap, true, true), cap);
}

// Baseline: one belief over all states (no split of the observable x), same solver.
void BenchObservableSplit(int max_n, double cap) {
  for (int n = 1; n <= std::min(2, max_n); ++n) {
    Model pomdp = MakeModel(n, 7);
    Run split = Solve(pomdp, 1e-2, cap, true);
    Run single = Solve(pomdp, 1e-2, cap, false);
    double a = split.result.seconds, b = single.result.seconds;
    std::printf(
        "N=%d to gap 1e-2: split x %.3f s (gap %.2e), single belief %.3f s (gap %.2e), ratio "
        "%.1fx\n",
        n, a, split.result.gap, b, single.result.gap, b / std::max(a, 1e-6));
  }
}

// The relaxations' grids of the N=4 model (40 points per triple axis, one trial): tensor
// backups on every core against vertex by vertex on one thread.
void BenchTensorGrids() {
  const Model m4 = MakeModel(4, 7);
  SolverOptions options;
  options.relaxations = m4.parts;  // not its own 4-D grid
  options.max_iterations = 1;
  options.max_seconds = 600;
  options.tuning.relaxation_seconds_fraction = 0.99;
  options.tuning.triple_grid_points = 40;
  const SolverResult tensor = SolvePomdp(m4.pomdp, options);
  options.tuning.tensor_grid_backups = false;
  options.threads = 1;
  const SolverResult vertex = SolvePomdp(m4.pomdp, options);
  std::printf(
      "N=4 grids (%d relaxations, triples 40 per axis): tensor %.2f s (upper %.4f), vertex by "
      "vertex "
      "%.2f s (upper %.4f), ratio %.1fx\n",
      tensor.num_relaxations_used, tensor.seconds, tensor.upper_bound, vertex.seconds,
      vertex.upper_bound, vertex.seconds / std::max(tensor.seconds, 1e-6));
}

// Parse time of the N=5 file (or N = max_n below 5): median of 7. False if a parse is wrong.
bool BenchParse(int max_n) {
  Pomdp model = MakeModel(std::min(5, std::max(1, max_n)), 7).pomdp;
  std::string text = FormatPomdp(model);
  std::vector<double> times;
  for (int k = 0; k < 7; ++k) {
    auto start = std::chrono::steady_clock::now();
    Pomdp parsed = ParsePomdp(text, "bench.pomdp");
    times.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    if (parsed.num_states() != model.num_states()) return false;
  }
  std::sort(times.begin(), times.end());
  std::printf("parse N=%d .pomdp (%zu bytes): median %.1f ms\n", std::min(5, max_n), text.size(),
              times[3]);
  return true;
}

// The time limit on a model whose setup alone is long: 2 states, 100000 actions, 1 s.
void BenchTimeLimit() {
  PomdpSpec wide;
  wide.discount = 0.95;
  wide.states = {"a", "b"};
  wide.observations = {"o"};
  const int num_actions = 100000;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> reward(-1, 1);
  for (int a = 0; a < num_actions; ++a) {
    wide.actions.push_back("a" + std::to_string(a));
    wide.transitions.push_back({{{1, 1.0}}, {{0, 1.0}}});
    wide.observation_probabilities.push_back({1.0, 1.0});
    wide.rewards.push_back({reward(rng), reward(rng)});
  }
  wide.initial_belief = {0.5, 0.5};
  const Pomdp wide_model(std::move(wide));
  SolverOptions limited;
  limited.max_seconds = 1;
  limited.target_gap = 0;
  const auto start = std::chrono::steady_clock::now();
  const SolverResult limited_result = SolvePomdp(wide_model, limited);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("time limit 1 s, 2 states x %d actions: stopped after %.3f s (ratio %.2f), %s\n",
              num_actions, wall, wall / limited.max_seconds,
              limited_result.termination == Termination::kTimeLimit ? "time limit" : "converged");
}

}  // namespace

int main() {
  const char* max_n_env = std::getenv("ONRAL_BENCH_MAX_N");
  const char* cap_env = std::getenv("ONRAL_BENCH_CAP");
  const int max_n = max_n_env ? std::atoi(max_n_env) : 5;
  const double cap = cap_env ? std::atof(cap_env) : 60.0;
  const char* baseline_env = std::getenv("ONRAL_BENCH_BASELINE");
  const bool baseline = !(baseline_env && std::string(baseline_env) == "0");
  const char* only_env = std::getenv("ONRAL_BENCH_ONLY");  // e.g. "3": that N only
  const int only = only_env ? std::atoi(only_env) : 0;
  BenchModels(max_n, only, cap, baseline);
  if (only > 0) return 0;
  BenchObservableSplit(max_n, cap);
  if (max_n >= 4) BenchTensorGrids();
  if (!BenchParse(max_n)) return 1;
  BenchTimeLimit();
  return 0;
}
