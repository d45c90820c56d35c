// onral-synth: synthetic raw recordings with known ground truth (data/synth/README.md).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

#include "common/atomic_file.h"
#include "common/progress.h"
#include "common/tool.h"
#include "data/synth/recording_generator.h"
#include "data/synth/synth_config.h"

namespace {

// A whole-number flag in [min, max], as typed: CLI11 alone would take "-5" for a sentinel.
template <typename T>
T ParseFlag(const std::string& flag, const std::string& text, T min, T max) {
  T value{};
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc() || end != text.data() + text.size() || value < min ||
      value > max) {
    throw onral::UsageError(flag + ": expected a whole number in [" + std::to_string(min) + ", " +
                            std::to_string(max) + "], got '" + text + "'");
  }
  return value;
}

// `onral-synth trial ...`: one trial on demand, as batch mode with the same seed renders it.
int RunTrialMode(int argc, char** argv) {
  namespace synth = onral::synth;
  CLI::App app{
      "Record one trial on demand: DIR/<object>/<behavior>/trial_<k>/ (and the background image "
      "extraction uses), byte for byte what batch mode with the same --objects, --seed and "
      "--config writes for that trial."};
  app.name("onral-synth trial");
  std::string out, config, object, behavior_name, trial, objects, seed;
  bool force = false;
  app.add_option("--out", out, "the recordings folder")->required();
  app.add_option("--object", object, "object name, e.g. obj_003")->required();
  app.add_option("--behavior", behavior_name,
                 "one of look,grasp,lift,hold,shake,drop,push,tap,poke,press")
      ->required();
  app.add_option("--trial", trial, "trial number, 1..9999")->required();
  app.add_option("--objects", objects, "number of sampled objects, as in batch mode (default 30)");
  app.add_option("--seed", seed, "master seed, as in batch mode (default 1)");
  app.add_option("--config", config, "JSON config, as in batch mode");
  app.add_flag("--force", force, "rewrite existing files");
  onral::ParseCommandLine(app, argc, argv);
  synth::GeneratorOptions options;
  const int number = ParseFlag("--trial", trial, 1, 9999);
  synth::Behavior behavior;
  try {
    behavior = synth::BehaviorFromString(behavior_name);
  } catch (const std::invalid_argument& e) {
    throw onral::UsageError(std::string("--behavior: ") + e.what());
  }
  if (app.count("--config") > 0) synth::ApplyConfigFile(config, options);
  if (app.count("--objects") > 0) options.num_objects = ParseFlag("--objects", objects, 0, 999);
  if (app.count("--seed") > 0)
    options.seed = ParseFlag<std::uint64_t>("--seed", seed, 0, UINT64_MAX);
  options.out_dir = out;
  options.force = force;
  try {
    options.Validate();
  } catch (const std::invalid_argument& e) {
    throw onral::UsageError(e.what());
  }
  onral::CheckWritableFolder(options.out_dir, "--out");
  std::filesystem::path folder;
  try {
    folder = synth::GenerateTrial(options, object, behavior, number);
  } catch (const std::invalid_argument& e) {
    throw onral::UsageError(std::string("--object: ") + e.what());
  }
  std::printf("%s\n", folder.string().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "trial") {
    return onral::RunTool("onral-synth", [&]() { return RunTrialMode(argc - 1, argv + 1); });
  }
  return onral::RunTool("onral-synth", [&]() {
    namespace synth = onral::synth;
    namespace fs = std::filesystem;
    CLI::App app{
        "Generate synthetic raw recordings (recordings/<object>/<behavior>/trial_<k>/: frames, "
        "audio.wav, haptics.csv, vibro.csv, fingers.csv, cloud.pcd) and labels.csv for objects "
        "with latent physical properties. Deterministic per seed; existing files are kept, so "
        "raising --trials or --objects writes only the new trials."};
    std::string out, config, behaviors, objects, trials, seed, threads;
    bool force = false, quiet = false;
    app.add_option("--out", out, "the recordings folder to write (e.g. out/synth/recordings)")
        ->required();
    app.add_option("--objects", objects,
                   "number of sampled objects obj_001.., 0..999 (default 30)");
    app.add_option("--trials", trials, "trials per object and behavior, 1..9999 (default 5)");
    app.add_option("--seed", seed, "master seed (default 1)");
    app.add_option("--behaviors", behaviors,
                   "comma-separated subset of look,grasp,lift,hold,shake,drop,push,tap,poke,press");
    app.add_option("--config", config, "JSON config (see data/synth/README.md); flags override it");
    app.add_option("--threads", threads, "worker threads, 0..256 (default 0: all cores)");
    app.add_flag("--force", force, "rewrite existing files");
    app.add_flag("--quiet", quiet, "no progress output");
    onral::ParseCommandLine(app, argc, argv);

    synth::GeneratorOptions options;
    // Flags first, so a bad flag is reported before the config is read.
    const int num_objects =
        app.count("--objects") > 0 ? ParseFlag("--objects", objects, 0, 999) : -1;
    const int num_trials = app.count("--trials") > 0 ? ParseFlag("--trials", trials, 1, 9999) : -1;
    const int num_threads =
        app.count("--threads") > 0 ? ParseFlag("--threads", threads, 0, 256) : 0;
    const std::uint64_t master_seed = app.count("--seed") > 0
                                          ? ParseFlag<std::uint64_t>("--seed", seed, 0, UINT64_MAX)
                                          : options.seed;
    std::vector<synth::Behavior> behavior_list;
    if (app.count("--behaviors") > 0) {
      std::stringstream list(behaviors);
      for (std::string name; std::getline(list, name, ',');) {
        synth::Behavior behavior;
        try {
          behavior = synth::BehaviorFromString(name);
        } catch (const std::invalid_argument& e) {
          throw onral::UsageError(std::string("--behaviors: ") + e.what());
        }
        if (std::find(behavior_list.begin(), behavior_list.end(), behavior) !=
            behavior_list.end()) {
          throw onral::UsageError("--behaviors: '" + name + "' appears twice");
        }
        behavior_list.push_back(behavior);
      }
      if (behavior_list.empty())
        throw onral::UsageError("--behaviors: expected at least one behavior");
    }
    std::error_code error;
    if (out.empty()) throw onral::UsageError("--out: expected a folder, got ''");
    if (fs::exists(out, error) && !fs::is_directory(out, error)) {
      throw onral::UsageError("--out " + out + ": is not a folder");
    }
    if (app.count("--config") > 0) {
      if (!fs::exists(config, error))
        throw onral::UsageError("--config " + config + ": no such file");
      if (fs::is_directory(config, error))
        throw onral::UsageError("--config " + config + ": is a directory");
      synth::ApplyConfigFile(config, options);
    }
    options.out_dir = out;
    if (num_objects >= 0) options.num_objects = num_objects;
    if (num_trials >= 0) options.num_trials = num_trials;
    if (app.count("--seed") > 0) options.seed = master_seed;
    if (!behavior_list.empty()) options.behaviors = behavior_list;
    if (num_threads > 0) {
      options.threads = num_threads;
    } else if (config.empty() || options.threads == 1) {
      options.threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 256u));
    }
    options.force = force;
    try {
      options.Validate();
    } catch (const std::invalid_argument& e) {
      throw onral::UsageError(e.what());
    }
    std::vector<synth::ObjectProperties> objects_list;
    try {
      objects_list = synth::ListObjects(options);
    } catch (const std::invalid_argument& e) {  // an extra object's name: only configs have them
      throw std::runtime_error(config + ": extra_objects: " + e.what());
    }
    if (objects_list.empty()) {
      throw onral::UsageError(
          "--objects 0 and no extra_objects in the config: nothing to generate");
    }

    const std::size_t total = objects_list.size() * options.behaviors.size() *
                              static_cast<std::size_t>(options.num_trials);
    onral::CheckWritableFolder(options.out_dir, "--out");
    onral::RemoveStaleTemporaryFiles(options.out_dir, true);  // left by a generator that was killed
    std::unique_ptr<onral::Progress> bar;
    if (!quiet)
      bar = std::make_unique<onral::Progress>("onral-synth", total, onral::StderrIsTerminal(), 10,
                                              "trials");
    const synth::GeneratorResult result =
        synth::GenerateRecordings(options, [&](const synth::GeneratorProgress&) {
          if (bar) bar->Advance();
        });
    if (bar) bar->Finish();
    std::fprintf(stderr,
                 "onral-synth: %zu objects; %zu trials written, %zu already present; %zu files, "
                 "%.1f MB in %s\n",
                 result.objects.size(), result.trials_written, result.trials_skipped,
                 result.files_written, result.bytes_written / 1e6, out.c_str());
    return 0;
  });
}
