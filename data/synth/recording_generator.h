#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "data/synth/behavior_motion.h"
#include "data/synth/camera_frames.h"
#include "data/synth/object_properties.h"

namespace onral::synth {

/// How each trial is rendered. Changing these changes the bytes, so they are part of the
/// generation signature (synth.json) together with the seed.
struct RenderOptions {
  CameraOptions camera;
  int audio_rate_hz = 16000;
  double vibro_rate_hz = 500.0;
  int cloud_points = 500;
  void Validate() const;
};

/// Options of GenerateRecordings(). Defaults: the default synthetic set.
struct GeneratorOptions {
  std::filesystem::path out_dir;                // the recordings/ folder itself
  int num_objects = 30;                         // obj_001 .. obj_<n>, sampled from the seed
  std::vector<ObjectProperties> extra_objects;  // configured objects, after the sampled ones
  int num_trials = 5;                           // trial_1 .. trial_<n> per object and behavior
  std::uint64_t seed = 1;
  std::vector<Behavior> behaviors = AllBehaviors();
  RenderOptions render;
  AttributeRules rules;
  int threads = 1;
  bool force = false;  // rewrite existing files (otherwise existing files are left untouched)
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// One file of a trial: its path relative to the trial folder, and its bytes.
struct TrialFile {
  std::string name;  // "audio.wav", "frames/0001.png", ...
  std::string bytes;
};

/// The file names a trial of `behavior` has under `render` (without rendering it).
std::vector<std::string> TrialFileNames(Behavior behavior, const RenderOptions& render);

/// Renders every modality of one trial; deterministic in (seed, object, behavior, trial).
std::vector<TrialFile> RenderTrial(const ObjectProperties& object, Behavior behavior, int trial,
                                   std::uint64_t seed, const RenderOptions& render);

/// The objects of a generation: the sampled ones, then the configured extras.
/// @throws std::invalid_argument on duplicate names.
std::vector<ObjectProperties> ListObjects(const GeneratorOptions& options);

struct GeneratorProgress {
  std::size_t trials_done = 0;
  std::size_t trials_total = 0;
};

struct GeneratorResult {
  std::size_t trials_written = 0;  // trials with at least one file (re)written
  std::size_t trials_skipped = 0;  // trials whose files all existed
  std::size_t files_written = 0;
  std::uint64_t bytes_written = 0;
  std::vector<ObjectProperties> objects;
};

/// Writes <out>/<object>/<behavior>/trial_<k>/..., <out>/labels.csv, <out>/properties.csv
/// and <out>/synth.json (the generation signature), every file atomically. Existing files are
/// left untouched unless options.force. @throws std::runtime_error if <out> holds recordings
/// of another seed or render setup (unless force), or on I/O errors.
GeneratorResult GenerateRecordings(
    const GeneratorOptions& options,
    const std::function<void(const GeneratorProgress&)>& progress = {});

/// One trial on demand (a live robot's stand-in): the trial `trial` of `behavior` on the object
/// named `object` among ListObjects(options), rendered as GenerateRecordings() would render it,
/// written under options.out_dir/<object>/<behavior>/trial_<trial>/ with the background image
/// extraction looks up for it (look's close-up, or the workspace camera's). Existing files are
/// kept unless options.force. Returns the trial folder. @throws std::invalid_argument naming
/// the object when it is not one of the generation's; std::runtime_error on I/O errors.
std::filesystem::path GenerateTrial(const GeneratorOptions& options, const std::string& object,
                                    Behavior behavior, int trial);

}  // namespace onral::synth
