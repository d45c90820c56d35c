// onral-session: the On-RAL loop driven live by a robot, one JSON request a line on stdin, one
// JSON reply a line on stdout (docs/session.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <string>

#include "common/tool.h"
#include "plan/experiment/config.h"
#include "session/session.h"

int main(int argc, char** argv) {
  return onral::RunTool("onral-session", [&]() {
    namespace fs = std::filesystem;
    using namespace onral;
    CLI::App app{
        "The On-RAL loop driven live: requests query, observed, failed, label, retrain, status on "
        "stdin (one JSON object a line), one JSON reply a line on stdout. State under --state is "
        "written atomically before each reply; a killed session restarted on it resumes exactly."};
    std::string state_dir, dataset_dir, config_path, recordings_dir;
    std::vector<std::string> overrides;
    int batch = 0, threads = 1;
    bool always_learn = false;
    app.add_option("--state", state_dir,
                   "the session's folder (created on first use, resumed after)")
        ->required();
    app.add_option("--dataset-dir", dataset_dir, "a learned dataset folder (onral-learn run)")
        ->required();
    app.add_option(
        "--config", config_path,
        "an experiment config (pipelines/configs/*.json): strategy, costs, ITRS, solver, learn; "
        "any of the loop's strategies (docs/session.md, \"Strategies\")");
    app.add_option("--set", overrides, "key=value over the config (as onral-experiment)");
    app.add_option("--recordings", recordings_dir,
                   "relative trial_dir of observed requests are taken from here");
    app.add_option("--batch", batch,
                   "labeled queries that trigger a retraining (0: the config's trials_per_batch, "
                   "else 40 for N = 1, 50 for N > 1)")
        ->capture_default_str();
    app.add_flag("--always-learn", always_learn, "N > 1: learn from wrong answers too");
    app.add_option("--threads", threads,
                   "threads for extraction and learning (any count: the same answers)")
        ->capture_default_str();
    ParseCommandLine(app, argc, argv);
    if (batch < 0) throw UsageError("--batch " + std::to_string(batch) + ": expected >= 0");
    if (threads < 1) throw UsageError("--threads " + std::to_string(threads) + ": expected >= 1");
    try {
      plan::CheckInputFolder(dataset_dir, "--dataset-dir");
      if (!config_path.empty()) plan::CheckInputFile(config_path, "--config");
    } catch (const InputError& e) {
      throw UsageError(e.what());
    }
    // Without a config: the loop's defaults, costs from the dataset folder's costs.csv.
    nlohmann::json json = config_path.empty() ? nlohmann::json{{"dataset", "session"}}
                                              : plan::ReadConfigFile(config_path);
    std::map<std::string, std::string> origins;
    for (const auto& o : overrides) {
      const auto eq = o.find('=');
      if (eq != std::string::npos) origins[o.substr(0, eq)] = "--set " + o;
    }
    try {
      plan::ApplyOverrides(&json, overrides);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--set ") + e.what());
    }
    if (!json.is_object()) throw InputError(config_path + ": expected a JSON object");
    json["dataset_dir"] = dataset_dir;
    origins["dataset_dir"] = "--dataset-dir " + dataset_dir;
    plan::ExperimentConfig config;
    try {
      config = plan::ParseExperimentConfig(
          json, config_path.empty() ? "(default config)" : config_path, origins);
    } catch (const plan::ConfigError& e) {
      if (e.from_command_line) throw UsageError(e.what());
      throw;
    }
    session::SessionOptions options;
    options.state_dir = state_dir;
    options.dataset_dir = dataset_dir;
    options.recordings_dir = recordings_dir;
    options.loop = config.loop;
    options.batch = batch;
    options.always_learn = always_learn;
    options.num_threads = threads;
    try {
      options.Validate();
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--config: ") + e.what());
    }
    const auto session = session::Session::Open(options);
    std::fprintf(stderr, "onral-session: ready on %s\n", state_dir.c_str());
    for (std::string line; std::getline(std::cin, line);) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const std::string reply = session->Handle(line);
      std::fwrite(reply.data(), 1, reply.size(), stdout);
      std::fputc('\n', stdout);
      std::fflush(stdout);
    }
    return 0;
  });
}
