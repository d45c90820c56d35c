// The solver's golden outputs: the bench's On-RAL models (N = 1..5, the hard N = 2 and N = 3)
// solved for fixed trial counts, with no time limit in reach, on one thread and on two. Their
// bounds, to 17 digits, and sizes must equal tests/plan/solver/golden/solver_bounds.txt: a change
// that alters them is meant to (its own commit, saying why). ONRAL_GOLDEN_UPDATE=1 rewrites
// the file instead.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "bench/bench_models.h"
#include "plan/solver.h"

namespace onral::plan {
namespace {

const char* const kGoldenPath = ONRAL_SOURCE_DIR "/tests/plan/solver/golden/solver_bounds.txt";

std::string Line(const std::string& name, int threads, const SolverResult& r) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer,
                "%s threads=%d lower=%.17g upper=%.17g vectors=%d points=%d trials=%ld "
                "relaxations=%d controller=%ld",
                name.c_str(), threads, r.lower_bound, r.upper_bound, r.num_vectors,
                r.num_belief_points, r.iterations, r.num_relaxations_used, r.controller_vectors);
  return buffer;
}

// Coarser grids than the defaults keep the test short; every part of the solver still runs
// (the product grids of 1 to 4 bits, the controller at N = 5, the policy-graph passes).
std::string Solve(const std::string& name, const bench::BenchModel& model, long trials) {
  std::string lines;
  for (int threads : {1, 2}) {
    SolverOptions options;
    options.relaxations = model.relaxations;
    options.tuning.relaxation_grid_points = 100;
    options.tuning.pair_grid_points = 30;
    options.tuning.triple_grid_points = 16;
    options.tuning.quad_grid_points = 8;
    options.tuning.controller_grid_points = 5;
    options.tuning.policy_graph_iteration = 16;
    options.target_gap = 0;
    options.max_iterations = trials;
    options.max_seconds = 1e6;  // never reached: every phase runs to its own end
    options.threads = threads;
    lines += Line(name, threads, SolvePomdp(model.pomdp, options)) + "\n";
  }
  return lines;
}

TEST(SolverGolden, BenchModelsGiveTheRecordedBounds) {
  std::string actual;
  actual += Solve("N=1", bench::MakeBenchModel(1, 7), 100);
  actual += Solve("N=2", bench::MakeBenchModel(2, 7), 100);
  actual += Solve("N=3", bench::MakeBenchModel(3, 7), 60);
  actual += Solve("N=4", bench::MakeBenchModel(4, 7), 40);
  actual += Solve("N=5", bench::MakeBenchModel(5, 7), 30);
  actual += Solve("N=2h", bench::MakeBenchModel(2, 7, 0.75), 100);
  actual += Solve("N=3h", bench::MakeBenchModel(3, 7, 0, 2), 60);
  const char* update = std::getenv("ONRAL_GOLDEN_UPDATE");
  if (update && std::string(update) == "1") {
    std::ofstream(kGoldenPath) << actual;
    GTEST_SKIP() << "rewrote " << kGoldenPath;
  }
  std::ifstream in(kGoldenPath);
  ASSERT_TRUE(in) << kGoldenPath << ": cannot open for reading";
  std::stringstream expected;
  expected << in.rdbuf();
  EXPECT_EQ(actual, expected.str()) << "the solver's bounds differ from " << kGoldenPath;
}

}  // namespace
}  // namespace onral::plan
