// onral-experiment: one run of the On-RAL loop (Algorithm 1) per seed, from a JSON config.
#include <CLI/CLI.hpp>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/tool.h"
#include "common/version.h"
#include "learn/artefacts.h"
#include "learn/dataset.h"
#include "learn/observation_model.h"
#include "plan/experiment/config.h"
#include "plan/experiment/loop.h"
#include "plan/experiment/output.h"

namespace {

namespace fs = std::filesystem;

// The files of a run, curve.csv last: it is the make target of a run.
const char* const kOutputs[] = {"trials.jsonl",
                                "attribute_accuracy.csv",
                                "observation_check.csv",
                                "calibration.csv",
                                "run.json",
                                "curve.csv"};

// --seed as typed: CLI11 would take "-1" for a long and a sentinel would hide it.
std::uint64_t ParseSeed(const std::string& text) {
  std::uint64_t seed = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), seed);
  if (text.empty() || error != std::errc() || end != text.data() + text.size()) {
    throw onral::UsageError("--seed: expected a whole number in [0, 18446744073709551615], got '" +
                            text + "'");
  }
  return seed;
}

// Fails unless `out` is or can become a folder: run last, the run's hours would be lost.
void CheckOutFolder(const fs::path& out) {
  std::error_code error;
  if (fs::exists(out, error)) {
    if (!fs::is_directory(out, error))
      throw onral::UsageError("--out " + out.string() + ": is not a folder");
    for (const char* name : kOutputs) {
      if (fs::is_directory(out / name, error))
        throw onral::InputError((out / name).string() + ": is a directory");
    }
    return;
  }
  for (fs::path parent = fs::absolute(out, error).parent_path(); !parent.empty();
       parent = parent.parent_path()) {
    if (fs::exists(parent, error)) {
      if (!fs::is_directory(parent, error)) {
        throw onral::UsageError("--out " + out.string() + ": " + parent.string() +
                                " is not a folder");
      }
      break;
    }
    if (parent == parent.root_path()) break;
  }
}

// Creates the output folder and writes (then removes) a temporary file in it, as the final
// writes will.
void ProbeOutFolder(const fs::path& out) {
  try {
    onral::AtomicFileWriter probe(out / kOutputs[0]);
  } catch (const std::exception& e) {
    throw onral::InputError("--out " + out.string() + ": cannot write there (" + e.what() + ")");
  }
}

}  // namespace

int main(int argc, char** argv) {
  return onral::RunTool("onral-experiment", [&] {
    using namespace onral;
    using namespace onral::plan;
    CLI::App app{
        "onral-experiment: runs the On-RAL loop (ITRS or a baseline) and writes curve.csv, "
        "attribute_accuracy.csv, trials.jsonl and run.json"};
    std::string config_path, out_dir, dataset_dir, seed_text;
    std::vector<std::string> overrides;
    int threads = 1;
    app.add_option("--config", config_path, "JSON config (docs/experiments.md)")->required();
    app.add_option("--out", out_dir, "output folder of this run")->required();
    app.add_option("--seed", seed_text, "run this seed (default: the config's first seed)");
    app.add_option("--dataset-dir", dataset_dir, "override the config's dataset_dir");
    app.add_option("--set", overrides, "override a config key: key=value (dotted keys for nested)");
    app.add_option("--threads", threads, "threads, 1..256 (results do not depend on it)");
    ParseCommandLine(app, argc, argv);

    // Everything is checked before the run starts: a run takes minutes to hours.
    if (threads < 1 || threads > 256) {
      throw UsageError("--threads: expected a whole number in [1, 256], got " +
                       std::to_string(threads));
    }
    // Errors in a value given on the command line name its flag.
    std::map<std::string, std::string> origins;
    for (const auto& o : overrides) {
      const auto eq = o.find('=');
      if (eq != std::string::npos) origins[o.substr(0, eq)] = "--set " + o;
    }
    if (app.count("--seed") > 0) {
      overrides.push_back("seeds=[" + std::to_string(ParseSeed(seed_text)) + "]");
      origins["seeds"] = "--seed " + seed_text;
    }
    if (out_dir.empty()) throw UsageError("--out: expected a folder, got ''");
    CheckOutFolder(out_dir);
    try {
      CheckInputFile(config_path, "--config");
    } catch (const InputError& e) {
      throw UsageError(e.what());
    }
    nlohmann::json json = ReadConfigFile(config_path);
    if (app.count("--dataset-dir") > 0) {
      try {
        CheckInputFolder(dataset_dir, "--dataset-dir");
      } catch (const InputError& e) {
        throw UsageError(e.what());
      }
    }
    try {
      ApplyOverrides(&json, overrides);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--set ") + e.what());
    }
    // Set after the --set overrides, as a string whatever it looks like (no JSON parse).
    if (app.count("--dataset-dir") > 0) {
      if (!json.is_object()) throw InputError(config_path + ": expected a JSON object");
      json["dataset_dir"] = dataset_dir;
      origins["dataset_dir"] = "--dataset-dir " + dataset_dir;
    }
    ExperimentConfig config;
    try {
      config = ParseExperimentConfig(json, config_path, origins);
      CheckDatasetFolder(config);
    } catch (const ConfigError& e) {
      if (e.from_command_line) throw UsageError(e.what());
      throw;
    }
    // One run, one seed: make experiments passes each of its SEEDS with --seed.
    if (config.seeds.size() > 1) {
      throw InputError(
          config_path + ": key 'seeds': lists " + std::to_string(config.seeds.size()) +
          " seeds but a run takes one; pass --seed (make experiments passes each of its SEEDS)");
    }
    config.loop.seed = config.seeds.at(0);
    config.loop.num_threads = threads;

    // attributes.txt is onral-learn's: refuse the output of a learn run that did not finish.
    learn::CheckLearnComplete(config.dataset_dir);
    const fs::path attributes_path = config.dataset_dir / "attributes.txt";
    CheckInputFile(attributes_path);
    CheckInputFile(config.dataset_dir / "labels.csv");
    CheckInputFolder(config.dataset_dir / "features");
    const auto attributes = learn::ReadAttributes(attributes_path);
    const learn::Dataset recorded =
        learn::LoadDataset(config.dataset_dir / "features", config.dataset_dir / "labels.csv");
    try {
      CheckExperimentInputs(config, recorded, attributes, attributes_path);
    } catch (const ConfigError& e) {
      if (e.from_command_line) throw UsageError(e.what());
      throw;
    }
    ProbeOutFolder(out_dir);
    RemoveStaleTemporaryFiles(out_dir);  // left by a run that was killed
    // The effective config: with the costs actually used.
    config.json["costs"] = config.loop.costs;

    auto start = std::chrono::steady_clock::now();
    std::fprintf(stderr, "onral-experiment: %s, %s, N=%d, seed %llu, %zu attributes, code %s\n",
                 config.dataset.c_str(), StrategyName(config.loop.strategy).c_str(),
                 config.loop.attributes_per_query,
                 static_cast<unsigned long long>(config.loop.seed), attributes.size(),
                 CodeVersion());
    const LoopResult result =
        RunOnralLoop(recorded, attributes, config.loop, [](const CurvePoint& p) {
          std::fprintf(stderr,
                       "  batch %2d  %.3f h  accuracy %.3f  cost %.1f s  (learn %.1fs, %d solves "
                       "%.1fs, trials %.1fs)\n",
                       p.batch, p.training_cost_hours, p.test_accuracy, p.mean_test_cost,
                       p.learn_seconds, p.num_solves, p.solve_seconds, p.trial_seconds);
        });
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto provenance = Provenance(config.json, config.loop.seed);
    const fs::path out(out_dir);
    WriteFileAtomically(out / "trials.jsonl", FormatTrialsJsonl(result, provenance));
    WriteFileAtomically(out / "attribute_accuracy.csv", FormatAttributeCsv(result, provenance));
    WriteFileAtomically(out / "observation_check.csv",
                        FormatObservationCheckCsv(result, provenance));
    WriteFileAtomically(out / "calibration.csv", FormatCalibrationCsv(result, provenance));
    WriteFileAtomically(out / "run.json", FormatRunJson(result, provenance));
    WriteFileAtomically(out / "curve.csv", FormatCurveCsv(result, provenance));
    std::fprintf(
        stderr, "onral-experiment: %ld simulated actions in %.1f s (%.0f per second) -> %s\n",
        result.num_simulated_steps, seconds, result.num_simulated_steps / seconds, out_dir.c_str());
    for (const std::string& warning : RunWarnings(result)) {
      std::fprintf(stderr, "onral-experiment: warning: %s\n", warning.c_str());
    }
    return 0;
  });
}
