// onral-synth: synthetic raw recordings with known ground truth (data/synth/README.md).
#include <algorithm>
#include <cstdio>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>

#include "common/progress.h"
#include "common/tool.h"
#include "data/synth/recording_generator.h"
#include "data/synth/synth_config.h"

int main(int argc, char** argv) {
  return onral::RunTool("onral-synth", [&]() {
    namespace synth = onral::synth;
    CLI::App app{
        "Generate synthetic raw recordings (recordings/<object>/<behavior>/trial_<k>/: frames, "
        "audio.wav, haptics.csv, vibro.csv, fingers.csv, cloud.pcd) and labels.csv for objects "
        "with latent physical properties. Deterministic per seed; existing files are kept, so "
        "raising --trials or --objects writes only the new trials."};
    std::string out, config, behaviors;
    int objects = -1, trials = -1, threads = 0;
    std::uint64_t seed = 0;
    bool force = false, quiet = false;
    app.add_option("--out", out, "the recordings folder to write (e.g. out/synth/recordings)")->required();
    app.add_option("--objects", objects, "number of sampled objects obj_001.. (default 30)");
    app.add_option("--trials", trials, "trials per object and behavior (default 5)");
    app.add_option("--seed", seed, "master seed (default 1)");
    app.add_option("--behaviors", behaviors,
                   "comma-separated subset of look,grasp,lift,hold,shake,drop,push,tap,poke,press");
    app.add_option("--config", config, "JSON config (see data/synth/README.md); flags override it");
    app.add_option("--threads", threads, "worker threads (default: all cores)");
    app.add_flag("--force", force, "rewrite existing files");
    app.add_flag("--quiet", quiet, "no progress output");
    CLI11_PARSE(app, argc, argv);

    synth::GeneratorOptions options;
    if (!config.empty()) synth::ApplyConfigFile(config, options);
    options.out_dir = out;
    if (objects >= 0) options.num_objects = objects;
    if (trials >= 0) options.num_trials = trials;
    if (app.count("--seed") > 0) options.seed = seed;
    if (!behaviors.empty()) {
      options.behaviors.clear();
      std::stringstream list(behaviors);
      for (std::string name; std::getline(list, name, ',');) {
        try {
          options.behaviors.push_back(synth::BehaviorFromString(name));
        } catch (const std::invalid_argument& e) {
          throw onral::UsageError(std::string("--behaviors: ") + e.what());
        }
      }
    }
    if (threads > 0) {
      options.threads = threads;
    } else if (config.empty() || options.threads == 1) {
      options.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    }
    options.force = force;
    try {
      options.Validate();
    } catch (const std::invalid_argument& e) {
      throw onral::UsageError(e.what());
    }

    const std::size_t total = synth::ListObjects(options).size() * options.behaviors.size() *
                              static_cast<std::size_t>(options.num_trials);
    std::unique_ptr<onral::Progress> bar;
    if (!quiet) bar = std::make_unique<onral::Progress>("onral-synth", total, onral::StderrIsTerminal());
    const synth::GeneratorResult result = synth::GenerateRecordings(
        options, [&](const synth::GeneratorProgress&) {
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
