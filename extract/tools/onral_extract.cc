// onral-extract: raw recordings -> feature tables (recordings/<object>/<behavior>/trial_<k>/ ->
// features/<behavior>_<modality>.csv + labels.csv), with a per-trial cache; and
// `onral-extract surf IMAGE` to inspect our SURF keypoints; `onral-extract background` for the
// median image of a fixed camera (a background for object pixels).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/format.h"
#include "common/progress.h"
#include "common/tool.h"
#include "extract/image.h"
#include "extract/recordings.h"
#include "extract/surf.h"

namespace {

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream stream(text);
  for (std::string item; std::getline(stream, item, ',');) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

std::string SurfCsv(const onral::extract::SurfFeatures& features) {
  std::ostringstream out;
  out << "x,y,size,angle,response,octave";
  for (std::size_t k = 0; k < features.descriptor_size; ++k) out << ",d" << k;
  out << '\n';
  for (std::size_t i = 0; i < features.keypoints.size(); ++i) {
    const auto& kp = features.keypoints[i];
    out << onral::FormatDouble(kp.x) << ',' << onral::FormatDouble(kp.y) << ','
        << onral::FormatDouble(kp.size) << ',' << onral::FormatDouble(kp.angle) << ','
        << onral::FormatDouble(kp.response) << ',' << kp.octave;
    for (float v : features.descriptor(i)) {
      char text[32];
      std::snprintf(text, sizeof text, "%.9g", v);
      out << ',' << text;
    }
    out << '\n';
  }
  return out.str();
}

// A numeric flag's range, checked before any work (CLI11 takes "-5" as a value).
template <typename T>
void CheckRange(const char* flag, T value, T min, T max) {
  if (value >= min && value <= max) return;
  std::ostringstream what;
  what << flag << ": expected a whole number in [" << min << ", " << max << "], got " << value;
  throw onral::UsageError(what.str());
}

void CheckSurfFlags(const onral::extract::SurfOptions& surf, int extended, int upright) {
  if (!(surf.hessian_threshold >= 0 && std::isfinite(surf.hessian_threshold))) {
    std::ostringstream what;
    what << "--hessian: expected a number >= 0, got " << surf.hessian_threshold;
    throw onral::UsageError(what.str());
  }
  CheckRange("--octaves", surf.num_octaves, 1, 8);
  CheckRange("--intervals", surf.num_intervals, 1, 8);
  CheckRange("--extended", extended, 0, 1);
  CheckRange("--upright", upright, 0, 1);
}

void CheckInputFile(const std::string& what, const std::string& path) {
  std::error_code error;
  if (!std::filesystem::exists(path, error))
    throw onral::UsageError(what + " " + path + ": no such file");
  if (std::filesystem::is_directory(path, error))
    throw onral::UsageError(what + " " + path + ": is a directory");
}

void CheckOutputFile(const std::string& what, const std::string& path) {
  std::error_code error;
  if (path.empty()) throw onral::UsageError(what + ": expected a file name, got ''");
  if (std::filesystem::is_directory(path, error))
    throw onral::UsageError(what + " " + path + ": is a directory");
}

namespace ex = onral::extract;

// The default command: recordings -> feature tables, with the per-trial cache.
struct ExtractCommand {
  ex::ExtractOptions options;
  std::string recordings = "recordings", out, modalities, behaviors, pooling = "mean",
              codebook_objects;
  std::string seed_text;  // parsed as typed: CLI11 wraps "-1" into 2^64 - 1
  std::string finger_summary = "final";
  bool no_cache = false;
  int surf_extended = 1, surf_upright = 0, surf_object_only = 1;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = &parent;
    parent.add_option("--recordings", recordings, "folder of <object>/<behavior>/trial_<k>/")
        ->capture_default_str();
    parent.add_option("--out", out, "output folder (default $OUT_DIR/recordings)");
    parent.add_option(
        "--modalities", modalities,
        "comma list (default: every one a trial has, color only where frames are not gray; "
        "color,surf,flow,audio,vibro,haptics,fingers,shape)");
    parent.add_option("--behaviors", behaviors, "comma list (default all found)");
    parent.add_flag("--no-cache", no_cache, "recompute every trial");
    parent
        .add_option("--threads", options.num_threads,
                    "trials extracted at once (0 = hardware threads)")
        ->capture_default_str();
    parent
        .add_option("--color-bins", options.color.bins_per_channel,
                    "bins per RGB channel: 8 (512) or 4 (64)")
        ->capture_default_str();
    parent
        .add_option("--color-threshold", options.color.foreground_threshold,
                    "object pixel: sum |frame - background| above")
        ->capture_default_str();
    parent.add_option("--color-frames", options.color_max_frames, "frames per trial (0 = all)")
        ->capture_default_str();
    parent.add_option("--hessian", options.surf.hessian_threshold, "SURF Hessian threshold")
        ->capture_default_str();
    parent.add_option("--octaves", options.surf.num_octaves, "SURF octaves")->capture_default_str();
    parent.add_option("--intervals", options.surf.num_intervals, "SURF intervals per octave")
        ->capture_default_str();
    parent.add_option("--extended", surf_extended, "1: 128-d descriptors, 0: 64-d")
        ->capture_default_str();
    parent.add_option("--upright", surf_upright, "1: no orientation (U-SURF)")
        ->capture_default_str();
    parent.add_option("--surf-frames", options.surf_max_frames, "frames per trial for SURF")
        ->capture_default_str();
    parent
        .add_option("--surf-pooling", pooling,
                    "mean (mean descriptor) or bow (bag of visual words)")
        ->capture_default_str();
    parent.add_option("--codebook-size", options.codebook.num_words, "visual words (bow)")
        ->capture_default_str();
    parent.add_option("--codebook-objects", codebook_objects,
                      "comma list of training objects the codebook is fitted on (default all)");
    parent.add_option("--seed", seed_text,
                      "seed of the codebook and of point subsampling (default " +
                          std::to_string(options.codebook.seed) + ")");
    parent.add_option("--audio-time-bins", options.audio.time_bins)->capture_default_str();
    parent.add_option("--audio-frequency-bins", options.audio.frequency_bins)
        ->capture_default_str();
    parent.add_option("--audio-window", options.audio.window_size, "STFT window (samples)")
        ->capture_default_str();
    parent.add_option("--vibro-window", options.vibro.window_size, "STFT window (samples)")
        ->capture_default_str();
    parent.add_option("--haptic-bins", options.haptic_time_bins, "time bins per joint")
        ->capture_default_str();
    parent.add_option("--joints", options.num_joints, "required joints in haptics.csv (0 = any)")
        ->capture_default_str();
    parent
        .add_option("--finger-summary", finger_summary,
                    "final (final position per finger) or full (initial, final, minimum)")
        ->capture_default_str();
    parent
        .add_option("--surf-object-only", surf_object_only,
                    "1: with a background image, SURF keypoints on object pixels only")
        ->capture_default_str();
  }

  // Every flag is checked here, naming it: the library's checks name its structs' fields.
  void CheckFlags() {
    CheckRange("--threads", options.num_threads, 0, 256);
    CheckRange("--color-bins", options.color.bins_per_channel, 1, 64);
    CheckRange("--color-threshold", options.color.foreground_threshold, 0, 765);
    CheckRange("--color-frames", options.color_max_frames, 0, 100000);
    CheckSurfFlags(options.surf, surf_extended, surf_upright);
    CheckRange("--surf-frames", options.surf_max_frames, 0, 100000);
    CheckRange("--codebook-size", options.codebook.num_words, 1, 100000);
    CheckRange("--audio-time-bins", options.audio.time_bins, 1, 10000);
    CheckRange("--audio-frequency-bins", options.audio.frequency_bins, 1, 10000);
    CheckRange("--audio-window", options.audio.window_size, 16, 1 << 20);
    CheckRange("--vibro-window", options.vibro.window_size, 16, 1 << 20);
    CheckRange("--haptic-bins", options.haptic_time_bins, 1, 10000);
    CheckRange("--joints", options.num_joints, 0, 10000);
    CheckRange("--surf-object-only", surf_object_only, 0, 1);
    if (app->count("--seed") > 0) {
      const auto [end, error] = std::from_chars(
          seed_text.data(), seed_text.data() + seed_text.size(), options.codebook.seed);
      if (seed_text.empty() || error != std::errc() || end != seed_text.data() + seed_text.size()) {
        throw onral::UsageError(
            "--seed: expected a whole number in [0, 18446744073709551615], got '" + seed_text +
            "'");
      }
    }
  }

  // The folders: --recordings must be one; --out a folder or nothing yet.
  void CheckFolders() {
    std::error_code error;
    if (!std::filesystem::exists(recordings, error)) {
      throw onral::UsageError("--recordings " + recordings + ": no such folder");
    }
    if (!std::filesystem::is_directory(recordings, error)) {
      throw onral::UsageError("--recordings " + recordings + ": is not a folder");
    }
    options.recordings_dir = recordings;
    options.out_dir = out.empty() ? onral::EnvOr("OUT_DIR", "out") + "/recordings" : out;
    if (std::filesystem::exists(options.out_dir, error) &&
        !std::filesystem::is_directory(options.out_dir, error)) {
      const std::string what = options.out_dir.string() + ": is not a folder";
      throw onral::UsageError(out.empty() ? what + " (the default --out, $OUT_DIR/recordings)"
                                          : "--out " + what);
    }
  }

  // The list and choice flags into the library's options.
  void FillOptions() {
    if (app->count("--modalities") > 0) {
      options.modalities.clear();
      for (const auto& name : SplitList(modalities)) {
        ex::Modality modality;
        try {
          modality = ex::ModalityFromString(name);
        } catch (const std::invalid_argument& error) {
          throw onral::UsageError(std::string("--modalities: ") + error.what());
        }
        if (std::find(options.modalities.begin(), options.modalities.end(), modality) !=
            options.modalities.end()) {
          throw onral::UsageError("--modalities: '" + name + "' appears twice");
        }
        options.modalities.push_back(modality);
      }
      if (options.modalities.empty())
        throw onral::UsageError("--modalities: expected at least one modality");
    }
    // Without a list, colour only where the frames have colour (ExtractOptions).
    options.skip_gray_color = app->count("--modalities") == 0;
    options.behaviors = SplitList(behaviors);
    options.use_cache = !no_cache;
    options.surf.extended = surf_extended != 0;
    options.surf.upright = surf_upright != 0;
    options.surf_on_object_only = surf_object_only != 0;
    if (pooling == "bow") {
      options.surf_pooling = ex::SurfPooling::kBagOfWords;
    } else if (pooling != "mean") {
      throw onral::UsageError("--surf-pooling must be mean or bow, got '" + pooling + "'");
    }
    options.codebook_objects = SplitList(codebook_objects);
    if (finger_summary == "full") {
      options.finger_summary = ex::FingerSummaryKind::kFull;
    } else if (finger_summary != "final") {
      throw onral::UsageError("--finger-summary must be final or full, got '" + finger_summary +
                              "'");
    }
    options.shape.seed = options.codebook.seed;
    options.vibro.time_bins = options.audio.time_bins;
    options.vibro.frequency_bins = options.audio.frequency_bins;
  }

  int Run() {
    CheckFlags();
    CheckFolders();
    FillOptions();
    onral::CheckWritableFolder(options.out_dir,
                               out.empty() ? "the default --out ($OUT_DIR/recordings)" : "--out");
    onral::RemoveStaleTemporaryFiles(options.out_dir,
                                     true);  // left by an extraction that was killed
    std::unique_ptr<onral::Progress> bar;
    const auto report =
        ex::ExtractRecordings(options, [&](const std::filesystem::path&, int done, int total) {
          if (done == 0) {
            std::fprintf(stderr, "onral-extract: %d trials to extract from %s\n", total,
                         recordings.c_str());
            // Nothing to compute (all from the cache): no bar, whose end line would follow
            // the summary.
            if (total > 0) {
              bar = std::make_unique<onral::Progress>("onral-extract", total,
                                                      onral::StderrIsTerminal(), 10, "trials");
            }
            return;
          }
          bar->Advance();
          if (done == total) bar->Finish();
        });
    for (const auto& line : report.skipped)
      std::fprintf(stderr, "onral-extract: skipped: %s\n", line.c_str());
    for (const auto& line : report.removed)
      std::fprintf(stderr, "onral-extract: removed stale %s\n", line.c_str());
    for (const auto& line : report.errors)
      std::fprintf(stderr, "onral-extract: error: %s\n", line.c_str());
    // A result is one (trial, modality) feature row: what the cache holds.
    std::fprintf(stderr,
                 "onral-extract: %d trials (%d extracted, %d wholly from the cache); %d feature "
                 "rows (%d computed, %d "
                 "from the cache); %zu files written to %s\n",
                 report.num_trials, report.num_trials_computed,
                 report.num_trials - report.num_trials_computed,
                 report.num_computed + report.num_cached, report.num_computed, report.num_cached,
                 report.written.size(), options.out_dir.string().c_str());
    return report.ok() ? 0 : 1;
  }
};

// surf IMAGE: our SURF keypoints of one image as CSV.
struct SurfCommand {
  std::string image_path, surf_out;
  ex::SurfOptions surf_options;
  int extended = 1, upright = 0;
  CLI::App* app = nullptr;

  CLI::App* Add(CLI::App& parent) {
    app = parent.add_subcommand("surf", "write the SURF keypoints of one image as CSV");
    app->add_option("IMAGE", image_path, "image file (png, jpg)")->required();
    app->add_option("--hessian", surf_options.hessian_threshold)->capture_default_str();
    app->add_option("--octaves", surf_options.num_octaves)->capture_default_str();
    app->add_option("--intervals", surf_options.num_intervals)->capture_default_str();
    app->add_option("--extended", extended, "1: 128-d, 0: 64-d")->capture_default_str();
    app->add_option("--upright", upright, "1: no orientation")->capture_default_str();
    app->add_option("--out", surf_out, "CSV file (default stdout)");
    return app;
  }

  int Run() {
    CheckInputFile("IMAGE", image_path);
    CheckSurfFlags(surf_options, extended, upright);
    if (app->count("--out") > 0) CheckOutputFile("--out", surf_out);
    surf_options.extended = extended != 0;
    surf_options.upright = upright != 0;
    const auto features = ex::DetectAndDescribeSurf(ex::ReadImage(image_path), surf_options);
    const std::string csv = SurfCsv(features);
    if (surf_out.empty()) {
      std::fwrite(csv.data(), 1, csv.size(), stdout);
    } else {
      onral::WriteFileAtomically(surf_out, csv);
    }
    std::fprintf(stderr, "onral-extract: %s: %zu keypoints\n", image_path.c_str(),
                 features.keypoints.size());
    return 0;
  }
};

// background IMAGES: the per-pixel median, the empty scene of a fixed camera.
struct BackgroundCommand {
  std::vector<std::string> images;
  std::string out;

  CLI::App* Add(CLI::App& parent) {
    auto* app = parent.add_subcommand(
        "background", "write the per-pixel median of images (the empty scene of a fixed camera)");
    app->add_option("IMAGES", images, "images of one size")->required();
    app->add_option("--out", out, "output image (png)")->required();
    return app;
  }

  int Run() {
    for (const auto& path : images) CheckInputFile("IMAGES", path);
    CheckOutputFile("--out", out);
    std::vector<ex::Image> read;
    for (const auto& path : images) read.push_back(ex::ReadImage(path));
    ex::WriteImage(out, ex::MedianImage(read));
    std::fprintf(stderr, "onral-extract: median of %zu images -> %s\n", read.size(), out.c_str());
    return 0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  return onral::RunTool("onral-extract", [&] {
    CLI::App app{"Extract feature tables from raw recordings (see docs/extract.md)"};
    app.require_subcommand(0, 1);
    ExtractCommand extract;
    SurfCommand surf;
    BackgroundCommand background;
    extract.Add(app);
    CLI::App* surf_app = surf.Add(app);
    CLI::App* background_app = background.Add(app);
    onral::ParseCommandLine(app, argc, argv);
    if (background_app->parsed()) return background.Run();
    if (surf_app->parsed()) return surf.Run();
    return extract.Run();
  });
}
