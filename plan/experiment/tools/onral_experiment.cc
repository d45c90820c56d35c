// onral-experiment: one run of the On-RAL loop (Algorithm 1) per seed, from a JSON config.
#include <CLI/CLI.hpp>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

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

namespace onral::plan {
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
    throw UsageError("--seed: expected a whole number in [0, 18446744073709551615], got '" + text +
                     "'");
  }
  return seed;
}

// Fails unless `out` is or can become a folder: run last, the run's hours would be lost.
void CheckOutFolder(const fs::path& out) {
  std::error_code error;
  if (fs::exists(out, error)) {
    if (!fs::is_directory(out, error))
      throw UsageError("--out " + out.string() + ": is not a folder");
    for (const char* name : kOutputs) {
      if (fs::is_directory(out / name, error))
        throw InputError((out / name).string() + ": is a directory");
    }
    return;
  }
  for (fs::path parent = fs::absolute(out, error).parent_path(); !parent.empty();
       parent = parent.parent_path()) {
    if (fs::exists(parent, error)) {
      if (!fs::is_directory(parent, error)) {
        throw UsageError("--out " + out.string() + ": " + parent.string() + " is not a folder");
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
    AtomicFileWriter probe(out / kOutputs[0]);
  } catch (const std::exception& e) {
    throw InputError("--out " + out.string() + ": cannot write there (" + e.what() + ")");
  }
}

// The command line, one field per flag.
struct ToolOptions {
  std::string config_path, out_dir, dataset_dir, seed_text;
  std::vector<std::string> overrides;
  int threads = 1;
  bool has_seed = false, has_dataset_dir = false;
};

ToolOptions ParseFlags(int argc, char** argv) {
  CLI::App app{
      "onral-experiment: runs the On-RAL loop (ITRS or a baseline) and writes curve.csv, "
      "attribute_accuracy.csv, trials.jsonl and run.json"};
  ToolOptions flags;
  app.add_option("--config", flags.config_path, "JSON config (docs/experiments.md)")->required();
  app.add_option("--out", flags.out_dir, "output folder of this run")->required();
  app.add_option("--seed", flags.seed_text, "run this seed (default: the config's first seed)");
  app.add_option("--dataset-dir", flags.dataset_dir, "override the config's dataset_dir");
  app.add_option("--set", flags.overrides,
                 "override a config key: key=value (dotted keys for nested)");
  app.add_option("--threads", flags.threads, "threads, 1..256 (results do not depend on it)");
  ParseCommandLine(app, argc, argv);
  flags.has_seed = app.count("--seed") > 0;
  flags.has_dataset_dir = app.count("--dataset-dir") > 0;
  return flags;
}

// Runs `parse`; a ConfigError whose value came from a flag is a usage error.
void ReportFlagErrorsAsUsage(const std::function<void()>& parse) {
  try {
    parse();
  } catch (const ConfigError& e) {
    if (e.from_command_line) throw UsageError(e.what());
    throw;
  }
}

// The config file with the command line's overrides applied (--set, then --seed as "seeds",
// then --dataset-dir); `origins` gets the flag that gave each key.
nlohmann::json ReadConfigWithOverrides(const ToolOptions& flags, std::vector<std::string> overrides,
                                       std::map<std::string, std::string>* origins) {
  try {
    CheckInputFile(flags.config_path, "--config");
  } catch (const InputError& e) {
    throw UsageError(e.what());
  }
  nlohmann::json json = ReadConfigFile(flags.config_path);
  if (flags.has_dataset_dir) {
    try {
      CheckInputFolder(flags.dataset_dir, "--dataset-dir");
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
  if (flags.has_dataset_dir) {
    if (!json.is_object()) throw InputError(flags.config_path + ": expected a JSON object");
    json["dataset_dir"] = flags.dataset_dir;
    (*origins)["dataset_dir"] = "--dataset-dir " + flags.dataset_dir;
  }
  return json;
}

// The run's config from the file and the flags, with its one seed and the thread count.
// Everything is checked before the run starts: a run takes minutes to hours.
ExperimentConfig LoadConfig(const ToolOptions& flags) {
  if (flags.threads < 1 || flags.threads > 256) {
    throw UsageError("--threads: expected a whole number in [1, 256], got " +
                     std::to_string(flags.threads));
  }
  // Errors in a value given on the command line name its flag.
  std::vector<std::string> overrides = flags.overrides;
  std::map<std::string, std::string> origins;
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (eq != std::string::npos) origins[o.substr(0, eq)] = "--set " + o;
  }
  if (flags.has_seed) {
    overrides.push_back("seeds=[" + std::to_string(ParseSeed(flags.seed_text)) + "]");
    origins["seeds"] = "--seed " + flags.seed_text;
  }
  if (flags.out_dir.empty()) throw UsageError("--out: expected a folder, got ''");
  CheckOutFolder(flags.out_dir);
  const nlohmann::json json = ReadConfigWithOverrides(flags, std::move(overrides), &origins);
  ExperimentConfig config;
  ReportFlagErrorsAsUsage([&] {
    config = ParseExperimentConfig(json, flags.config_path, origins);
    CheckDatasetFolder(config);
  });
  // One run, one seed: make experiments passes each of its SEEDS with --seed.
  if (config.seeds.size() > 1) {
    throw InputError(
        flags.config_path + ": key 'seeds': lists " + std::to_string(config.seeds.size()) +
        " seeds but a run takes one; pass --seed (make experiments passes each of its SEEDS)");
  }
  config.loop.seed = config.seeds.at(0);
  config.loop.num_threads = flags.threads;
  return config;
}

// What the loop learns from: the dataset's attribute list and its recorded trials.
struct RunInputs {
  fs::path attributes_path;
  std::vector<std::string> attributes;
  learn::Dataset recorded;
};

RunInputs LoadInputs(const ExperimentConfig& config) {
  // attributes.txt is onral-learn's: refuse the output of a learn run that did not finish.
  learn::CheckLearnComplete(config.dataset_dir);
  RunInputs inputs;
  inputs.attributes_path = config.dataset_dir / "attributes.txt";
  CheckInputFile(inputs.attributes_path);
  CheckInputFile(config.dataset_dir / "labels.csv");
  CheckInputFolder(config.dataset_dir / "features");
  inputs.attributes = learn::ReadAttributes(inputs.attributes_path);
  inputs.recorded =
      learn::LoadDataset(config.dataset_dir / "features", config.dataset_dir / "labels.csv");
  ReportFlagErrorsAsUsage([&] {
    CheckExperimentInputs(config, inputs.recorded, inputs.attributes, inputs.attributes_path);
  });
  return inputs;
}

// The run, its progress on stderr: a line at the start and one per batch.
LoopResult RunLoop(const ExperimentConfig& config, const RunInputs& inputs) {
  std::fprintf(stderr, "onral-experiment: %s, %s, N=%d, seed %llu, %zu attributes, code %s\n",
               config.dataset.c_str(), StrategyName(config.loop.strategy).c_str(),
               config.loop.attributes_per_query, static_cast<unsigned long long>(config.loop.seed),
               inputs.attributes.size(), CodeVersion());
  return RunOnralLoop(inputs.recorded, inputs.attributes, config.loop, [](const CurvePoint& p) {
    std::fprintf(stderr,
                 "  batch %2d  %.3f h  accuracy %.3f  cost %.1f s  (learn %.1fs, %d solves "
                 "%.1fs, trials %.1fs)\n",
                 p.batch, p.training_cost_hours, p.test_accuracy, p.mean_test_cost, p.learn_seconds,
                 p.num_solves, p.solve_seconds, p.trial_seconds);
  });
}

// Writes the run's files in kOutputs' order, curve.csv last.
void WriteOutputs(const fs::path& out, const ExperimentConfig& config, const LoopResult& result) {
  const auto provenance = Provenance(config.json, config.loop.seed);
  WriteFileAtomically(out / "trials.jsonl", FormatTrialsJsonl(result, provenance));
  WriteFileAtomically(out / "attribute_accuracy.csv", FormatAttributeCsv(result, provenance));
  WriteFileAtomically(out / "observation_check.csv", FormatObservationCheckCsv(result, provenance));
  WriteFileAtomically(out / "calibration.csv", FormatCalibrationCsv(result, provenance));
  WriteFileAtomically(out / "run.json", FormatRunJson(result, provenance));
  WriteFileAtomically(out / "curve.csv", FormatCurveCsv(result, provenance));
}

// The closing lines on stderr: the simulation's speed, then the run's warnings.
void Report(const LoopResult& result, double seconds, const std::string& out_dir) {
  std::fprintf(
      stderr, "onral-experiment: %ld simulated actions in %.1f s (%.0f per second) -> %s\n",
      result.num_simulated_steps, seconds, result.num_simulated_steps / seconds, out_dir.c_str());
  for (const std::string& warning : RunWarnings(result)) {
    std::fprintf(stderr, "onral-experiment: warning: %s\n", warning.c_str());
  }
}

int RunExperiment(int argc, char** argv) {
  const ToolOptions flags = ParseFlags(argc, argv);
  ExperimentConfig config = LoadConfig(flags);
  const RunInputs inputs = LoadInputs(config);
  ProbeOutFolder(flags.out_dir);
  RemoveStaleTemporaryFiles(flags.out_dir);  // left by a run that was killed
  // The effective config: with the costs actually used.
  config.json["costs"] = config.loop.costs;
  const auto start = std::chrono::steady_clock::now();
  const LoopResult result = RunLoop(config, inputs);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  WriteOutputs(flags.out_dir, config, result);
  Report(result, seconds, flags.out_dir);
  return 0;
}

}  // namespace
}  // namespace onral::plan

int main(int argc, char** argv) {
  return onral::RunTool("onral-experiment", [&] { return onral::plan::RunExperiment(argc, argv); });
}
