// onral-experiment: one run of the On-RAL loop (Algorithm 1) per seed, from a JSON config.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/tool.h"
#include "common/version.h"
#include "learn/artefacts.h"
#include "learn/dataset.h"
#include "plan/experiment_config.h"
#include "plan/experiment_output.h"
#include "plan/onral_loop.h"

int main(int argc, char** argv) {
  return onral::RunTool("onral-experiment", [&] {
    using namespace onral;
    using namespace onral::plan;
    CLI::App app{"onral-experiment: runs the On-RAL loop (ITRS or a baseline) and writes curve.csv, "
                 "attribute_accuracy.csv, trials.jsonl and run.json"};
    std::string config_path, out_dir, dataset_dir;
    std::vector<std::string> overrides;
    long seed = -1;
    int threads = 1;
    app.add_option("--config", config_path, "JSON config (docs/experiments.md)")->required()->check(CLI::ExistingFile);
    app.add_option("--out", out_dir, "output folder of this run")->required();
    app.add_option("--seed", seed, "run this seed (default: the config's first seed)");
    app.add_option("--dataset-dir", dataset_dir, "override the config's dataset_dir");
    app.add_option("--set", overrides, "override a config key: key=value (dotted keys for nested)");
    app.add_option("--threads", threads, "threads (results do not depend on it)")->check(CLI::PositiveNumber);
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e);
    }
    std::ifstream in(config_path);
    nlohmann::json json = nlohmann::json::parse(in, nullptr, false);
    if (json.is_discarded()) throw InputError(config_path + ": not valid JSON");
    if (!dataset_dir.empty()) overrides.push_back("dataset_dir=\"" + dataset_dir + "\"");
    if (seed >= 0) overrides.push_back("seeds=[" + std::to_string(seed) + "]");
    ApplyOverrides(&json, overrides);
    ExperimentConfig config = ParseExperimentConfig(json, config_path);
    config.loop.seed = config.seeds.at(0);
    config.loop.num_threads = threads;
    // The effective config: with the costs actually used.
    config.json["costs"] = config.loop.costs;

    auto start = std::chrono::steady_clock::now();
    const auto attributes = learn::ReadAttributes(config.dataset_dir / "attributes.txt");
    const learn::Dataset recorded =
        learn::LoadDataset(config.dataset_dir / "features", config.dataset_dir / "labels.csv");
    std::fprintf(stderr, "onral-experiment: %s, %s, N=%d, seed %llu, %zu attributes, code %s\n",
                 config.dataset.c_str(), StrategyName(config.loop.strategy).c_str(),
                 config.loop.attributes_per_query, static_cast<unsigned long long>(config.loop.seed),
                 attributes.size(), CodeVersion());
    const LoopResult result = RunOnralLoop(recorded, attributes, config.loop, [](const CurvePoint& p) {
      std::fprintf(stderr, "  batch %2d  %.3f h  accuracy %.3f  cost %.1f s  (learn %.1fs, %d solves %.1fs, trials %.1fs)\n",
                   p.batch, p.training_cost_hours, p.test_accuracy, p.mean_test_cost, p.learn_seconds,
                   p.num_solves, p.solve_seconds, p.trial_seconds);
    });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto provenance = Provenance(config.json, config.loop.seed);
    const std::filesystem::path out(out_dir);
    WriteFileAtomically(out / "trials.jsonl", FormatTrialsJsonl(result, provenance));
    WriteFileAtomically(out / "attribute_accuracy.csv", FormatAttributeCsv(result, provenance));
    WriteFileAtomically(out / "observation_check.csv", FormatObservationCheckCsv(result, provenance));
    WriteFileAtomically(out / "run.json", FormatRunJson(result, provenance));
    // Written last: the make target of a run.
    WriteFileAtomically(out / "curve.csv", FormatCurveCsv(result, provenance));
    std::fprintf(stderr, "onral-experiment: %ld simulated actions in %.1f s (%.0f per second) -> %s\n",
                 result.num_simulated_steps, seconds, result.num_simulated_steps / seconds, out_dir.c_str());
    return 0;
  });
}
