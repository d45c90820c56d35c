// experiment_bench: trials simulated per second by the On-RAL loop, per strategy (median of 3
// repeats, ratio against Random Legal measured in the same run), and the wall time of the last
// `make experiments` that did work (the timing line pipelines/experiments.mk appends).
// Usage: experiment_bench [DATASET_DIR] (default $OUT_DIR/cy101; without it, a small in-memory
// dataset). Timing file: $ONRAL_EXPERIMENTS_TIMING, else $OUT_DIR/timing.csv, else out/timing.csv.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "learn/artefacts.h"
#include "learn/dataset.h"
#include "plan/experiment/loop.h"
#include "plan/onral_model.h"
#include "tests/plan/experiment/experiment_test_dataset.h"

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace onral;
  using namespace onral::plan;
  using Clock = std::chrono::steady_clock;
  const char* out_env = std::getenv("OUT_DIR");
  const fs::path out_dir = out_env ? fs::path(out_env) : fs::path("out");
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : out_dir / "cy101";
  learn::Dataset recorded;
  std::vector<std::string> attributes;
  LoopOptions options;
  std::string name;
  if (fs::exists(dir / "features") && fs::exists(dir / "attributes.txt") &&
      fs::exists(dir / "costs.csv")) {
    recorded = learn::LoadDataset(dir / "features", dir / "labels.csv");
    attributes = learn::ReadAttributes(dir / "attributes.txt");
    options.costs = ReadActionCosts(dir / "costs.csv");
    options.num_batches = 1;
    options.num_test_trials = 500;
    name = dir.string() + " (N=1, 1 batch of 40, 2 x 500 test trials)";
  } else {
    recorded = testing::SmallRecordedDataset();
    attributes = {"heavy", "red", "soft"};
    options.costs = testing::SmallCosts();
    options.num_batches = 2;
    options.trials_per_batch = 12;
    options.num_test_trials = 300;
    options.budget_seconds = 12;
    options.learn.folds.num_folds = 3;
    name = "in-memory 18 objects x 5 behaviors (N=1, 2 batches of 12, 3 x 300 test trials)";
  }
  options.itrs = {.alpha = 1, .beta = 40, .delta = 10000};
  options.learn.nested_fusion_weights = true;
  std::printf("experiment_bench: %s, 1 thread, median of 3\n", name.c_str());
  std::printf("%-18s %14s %16s %14s %8s\n", "strategy", "loop trials/s", "test trials/s",
              "actions/s", "ratio");
  double baseline = 0;
  for (Strategy strategy : {Strategy::kRandomLegal, Strategy::kRepeatedAssembly, Strategy::kItrs}) {
    options.strategy = strategy;
    std::vector<double> loop_rate, test_rate, action_rate;
    for (int repeat = 0; repeat < 3; ++repeat) {
      const auto start = Clock::now();
      const LoopResult r = RunOnralLoop(recorded, attributes, options);
      const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
      double trial_seconds = 0;
      for (const auto& p : r.curve) trial_seconds += p.trial_seconds;
      const double trials =
          static_cast<double>(r.trials.size()) + r.curve.size() * options.num_test_trials;
      loop_rate.push_back(trials / seconds);
      test_rate.push_back(trials / trial_seconds);
      action_rate.push_back(r.num_simulated_steps / seconds);
    }
    const double rate = Median(test_rate);
    if (strategy == Strategy::kRandomLegal) baseline = rate;
    std::printf("%-18s %14.0f %16.0f %14.0f %7.2fx\n", StrategyName(strategy).c_str(),
                Median(loop_rate), rate, Median(action_rate), rate / baseline);
  }
  std::printf(
      "(loop: the whole loop incl. learning and solving; test: trial simulation only; ratio: test "
      "trials/s "
      "against random-legal)\n");
  const char* timing_env = std::getenv("ONRAL_EXPERIMENTS_TIMING");
  const fs::path timing = timing_env ? fs::path(timing_env) : out_dir / "timing.csv";
  std::ifstream in(timing);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty() && line.rfind("finished", 0) != 0) last = line;
  }
  if (last.empty()) {
    std::printf("make experiments: no timing in %s (run make experiments first)\n",
                timing.string().c_str());
  } else {
    std::printf("make experiments: last full run (finished,seconds,makeflags) from %s: %s\n",
                timing.string().c_str(), last.c_str());
  }
  return 0;
}
