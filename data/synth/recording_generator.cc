#include "data/synth/recording_generator.h"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <mutex>
#include <set>
#include <stdexcept>
#include <system_error>

#include "common/atomic_file.h"
#include "common/parallel.h"
#include "data/synth/audio_synthesis.h"
#include "data/synth/point_cloud.h"
#include "data/synth/proprioception.h"
#include "data/synth/random.h"
#include "data/synth/synth_config.h"

namespace onral::synth {
namespace {

namespace fs = std::filesystem;

std::string FrameName(int index) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "frames/%04d.png", index);
  return buffer;
}

std::vector<std::string> Names(const char* prefix, int count) {
  std::vector<std::string> names;
  for (int i = 1; i <= count; ++i) names.push_back(prefix + std::to_string(i));
  return names;
}

// Writes `content` unless the file already holds exactly it (keeps its timestamp).
bool WriteIfChanged(const fs::path& path, const std::string& content) {
  std::error_code error;
  if (fs::exists(path, error)) {
    try {
      if (ReadFile(path) == content) return false;
    } catch (const std::runtime_error&) {
      // Unreadable: rewrite it.
    }
  }
  WriteFileAtomically(path, content);
  return true;
}

struct Job {
  const ObjectProperties* object;
  Behavior behavior;
  int trial;
};

}  // namespace

void RenderOptions::Validate() const {
  if (camera.width < 16 || camera.width > 4096)
    throw std::invalid_argument("RenderOptions::camera.width must be in [16, 4096]");
  if (camera.height < 16 || camera.height > 4096)
    throw std::invalid_argument("RenderOptions::camera.height must be in [16, 4096]");
  if (camera.frames < 2 || camera.frames > 9999)
    throw std::invalid_argument(
        "RenderOptions::camera.frames must be in [2, 9999] (optical flow needs two)");
  if (camera.look_frames < 1 || camera.look_frames > 9999)
    throw std::invalid_argument("RenderOptions::camera.look_frames must be in [1, 9999]");
  if (camera.png_compression < 0 || camera.png_compression > 9)
    throw std::invalid_argument("RenderOptions::camera.png_compression must be in [0, 9]");
  if (audio_rate_hz < 8000 || audio_rate_hz > 96000)
    throw std::invalid_argument("RenderOptions::audio_rate_hz must be in [8000, 96000]");
  if (vibro_rate_hz < 100 || vibro_rate_hz > 10000)
    throw std::invalid_argument("RenderOptions::vibro_rate_hz must be in [100, 10000]");
  if (cloud_points < 10 || cloud_points > 1000000)
    throw std::invalid_argument("RenderOptions::cloud_points must be in [10, 1000000]");
}

void GeneratorOptions::Validate() const {
  if (out_dir.empty()) throw std::invalid_argument("GeneratorOptions::out_dir must be set");
  if (num_objects < 0 || num_objects > 999)
    throw std::invalid_argument("GeneratorOptions::num_objects must be in [0, 999]");
  if (num_trials < 1 || num_trials > 9999)
    throw std::invalid_argument("GeneratorOptions::num_trials must be in [1, 9999]");
  if (behaviors.empty())
    throw std::invalid_argument("GeneratorOptions::behaviors must not be empty");
  if (threads < 1 || threads > 256)
    throw std::invalid_argument("GeneratorOptions::threads must be in [1, 256]");
  render.Validate();
}

std::vector<std::string> TrialFileNames(Behavior behavior, const RenderOptions& render) {
  std::vector<std::string> names;
  const bool look = behavior == Behavior::kLook;
  const int frames = look ? render.camera.look_frames : render.camera.frames;
  for (int k = 1; k <= frames; ++k) names.push_back(FrameName(k));
  if (look) {
    names.push_back("cloud.pcd");
    return names;
  }
  names.push_back("audio.wav");
  names.push_back("haptics.csv");
  names.push_back("vibro.csv");
  if (behavior == Behavior::kGrasp) names.push_back("fingers.csv");
  return names;
}

std::vector<TrialFile> RenderTrial(const ObjectProperties& object, Behavior behavior, int trial,
                                   std::uint64_t seed, const RenderOptions& render) {
  const std::string behavior_name = ToString(behavior);
  const std::uint64_t trial_seed =
      DeriveSeed(seed, {"trial", object.name, behavior_name, std::to_string(trial)});
  // One stream per modality, so options of one modality never shift another's noise.
  auto stream = [trial_seed](const char* modality) {
    return Random(DeriveSeed(trial_seed, {modality}));
  };
  Random motion_random = stream("motion");
  const Motion motion = SimulateBehavior(behavior, object, motion_random);
  std::vector<TrialFile> files;
  Random camera_random = stream("camera");
  std::vector<std::string> frames =
      RenderFrames(motion, object, camera_random, render.camera, behavior == Behavior::kLook);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    files.push_back({FrameName(static_cast<int>(k) + 1), std::move(frames[k])});
  }
  if (behavior == Behavior::kLook) {
    Random cloud_random = stream("cloud");
    files.push_back(
        {"cloud.pcd", FormatPcd(SampleVisibleSurface(object, cloud_random, render.cloud_points))});
    return files;
  }
  Random audio_random = stream("audio");
  files.push_back(
      {"audio.wav", EncodeWav(SynthesizeAudio(motion, object, audio_random, render.audio_rate_hz),
                              render.audio_rate_hz)});
  Random haptics_random = stream("haptics");
  files.push_back(
      {"haptics.csv", FormatSignalCsv(SimulateJointEfforts(motion, object, haptics_random),
                                      Names("j", kNumJoints), 4)});
  Random vibro_random = stream("vibro");
  files.push_back({"vibro.csv", FormatSignalCsv(SimulateAccelerometer(motion, object, vibro_random,
                                                                      render.vibro_rate_hz),
                                                {"ax", "ay", "az"}, 4)});
  if (behavior == Behavior::kGrasp) {
    Random finger_random = stream("fingers");
    files.push_back({"fingers.csv", FormatSignalCsv(SimulateFingers(motion, object, finger_random),
                                                    Names("f", kNumFingerValues), 4)});
  }
  return files;
}

std::vector<ObjectProperties> ListObjects(const GeneratorOptions& options) {
  std::vector<ObjectProperties> objects;
  std::set<std::string> names;
  for (int i = 1; i <= options.num_objects; ++i) {
    objects.push_back(SampleObject(options.seed, ObjectName(i)));
    names.insert(objects.back().name);
  }
  for (const ObjectProperties& extra : options.extra_objects) {
    if (extra.name.empty() || extra.name.find_first_of("/\\,") != std::string::npos) {
      throw std::invalid_argument("object name '" + extra.name +
                                  "' must be non-empty without / \\ ,");
    }
    if (!names.insert(extra.name).second) {
      throw std::invalid_argument("object name '" + extra.name + "' appears twice");
    }
    objects.push_back(extra);
  }
  return objects;
}

GeneratorResult GenerateRecordings(const GeneratorOptions& options,
                                   const std::function<void(const GeneratorProgress&)>& progress) {
  options.Validate();
  GeneratorResult result;
  result.objects = ListObjects(options);
  const fs::path& out = options.out_dir;

  const std::string signature = GenerationSignature(options);
  const fs::path signature_path = out / "synth.json";
  std::error_code error;
  if (fs::exists(signature_path, error) && !options.force &&
      ReadFile(signature_path) != signature) {
    throw std::runtime_error(signature_path.string() +
                             ": the recordings there were generated with another seed, render "
                             "options or model version; use another folder or --force");
  }
  WriteIfChanged(signature_path, signature);

  std::vector<Job> jobs;
  for (const ObjectProperties& object : result.objects) {
    for (Behavior behavior : options.behaviors) {
      for (int trial = 1; trial <= options.num_trials; ++trial)
        jobs.push_back({&object, behavior, trial});
    }
  }
  std::mutex mutex;  // guards result counters and progress
  GeneratorProgress state{0, jobs.size()};
  RunParallel(jobs.size(), std::max(options.threads, 1), [&](std::size_t i) {
    const Job& job = jobs[i];
    const fs::path folder =
        out / job.object->name / ToString(job.behavior) / ("trial_" + std::to_string(job.trial));
    bool complete = !options.force;
    for (const std::string& name : TrialFileNames(job.behavior, options.render)) {
      if (!complete) break;
      std::error_code ignored;
      complete = fs::exists(folder / name, ignored);
    }
    std::size_t files = 0;
    std::uint64_t bytes = 0;
    if (!complete) {
      for (const TrialFile& file :
           RenderTrial(*job.object, job.behavior, job.trial, options.seed, options.render)) {
        const fs::path path = folder / file.name;
        std::error_code ignored;
        if (!options.force && fs::exists(path, ignored)) continue;
        WriteFileAtomically(path, file.bytes);
        ++files;
        bytes += file.bytes.size();
      }
    }
    std::lock_guard lock(mutex);
    if (complete) {
      ++result.trials_skipped;
    } else {
      ++result.trials_written;
    }
    result.files_written += files;
    result.bytes_written += bytes;
    ++state.trials_done;
    if (progress) progress(state);
  });

  // The empty scenes (data/recording_layout.md, "camera"): the fixed workspace camera for
  // every manipulation behavior, and per object the look close-up, nearest to look's trials.
  const bool has_look = std::find(options.behaviors.begin(), options.behaviors.end(),
                                  Behavior::kLook) != options.behaviors.end();
  if (has_look) {
    const std::string look_background = RenderBackground(options.render.camera, true);
    for (const ObjectProperties& object : result.objects) {
      if (WriteIfChanged(out / object.name / ToString(Behavior::kLook) / "background.png",
                         look_background))
        ++result.files_written;
    }
  }
  if (options.behaviors.size() > (has_look ? 1u : 0u) &&
      WriteIfChanged(out / "background.png", RenderBackground(options.render.camera, false))) {
    ++result.files_written;
  }
  if (WriteIfChanged(out / "labels.csv", FormatLabelsCsv(result.objects, options.rules)))
    ++result.files_written;
  if (WriteIfChanged(out / "properties.csv", FormatPropertiesCsv(result.objects)))
    ++result.files_written;
  return result;
}

fs::path GenerateTrial(const GeneratorOptions& options, const std::string& object,
                       Behavior behavior, int trial) {
  options.Validate();
  if (trial < 1) throw std::invalid_argument("trial must be >= 1, got " + std::to_string(trial));
  const std::vector<ObjectProperties> objects = ListObjects(options);
  const auto it = std::find_if(objects.begin(), objects.end(),
                               [&](const ObjectProperties& o) { return o.name == object; });
  if (it == objects.end()) {
    std::string names =
        objects.empty() ? "none" : objects.front().name + ".." + objects.back().name;
    throw std::invalid_argument("object '" + object + "' is not one of the " +
                                std::to_string(objects.size()) + " objects of this generation (" +
                                names + ")");
  }
  const fs::path folder =
      options.out_dir / object / ToString(behavior) / ("trial_" + std::to_string(trial));
  for (const TrialFile& file : RenderTrial(*it, behavior, trial, options.seed, options.render)) {
    std::error_code ignored;
    if (!options.force && fs::exists(folder / file.name, ignored)) continue;
    WriteFileAtomically(folder / file.name, file.bytes);
  }
  // The background batch mode writes nearest to this trial (see GenerateRecordings()).
  if (behavior == Behavior::kLook) {
    WriteIfChanged(options.out_dir / object / ToString(Behavior::kLook) / "background.png",
                   RenderBackground(options.render.camera, true));
  } else {
    WriteIfChanged(options.out_dir / "background.png",
                   RenderBackground(options.render.camera, false));
  }
  return folder;
}

}  // namespace onral::synth
