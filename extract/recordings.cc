#include "extract/recordings.h"

#include <algorithm>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "common/csv.h"
#include "common/parallel.h"
#include "extract/feature_table.h"
#include "extract/image.h"
#include "extract/signal.h"
#include "extract/time_series.h"
#include "extract/trial_cache.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

constexpr Modality kModalities[] = {Modality::kColor,   Modality::kSurf,  Modality::kFlow,
                                    Modality::kAudio,   Modality::kVibro, Modality::kHaptics,
                                    Modality::kFingers, Modality::kShape};

struct Trial {
  std::string object, behavior;
  int number = 0;
  fs::path dir;
};

std::vector<Trial> FindTrials(const ExtractOptions& options, std::vector<std::string>& skipped) {
  if (!fs::is_directory(options.recordings_dir)) {
    throw std::runtime_error(options.recordings_dir.string() + ": not a folder of recordings");
  }
  const std::set<std::string> wanted(options.behaviors.begin(), options.behaviors.end());
  std::vector<Trial> trials;
  for (const auto& object : fs::directory_iterator(options.recordings_dir)) {
    if (!object.is_directory() || object.path().filename().string() == "extract_cache") continue;
    for (const auto& behavior : fs::directory_iterator(object.path())) {
      if (!behavior.is_directory()) continue;
      const std::string behavior_name = behavior.path().filename().string();
      if (!wanted.empty() && !wanted.contains(behavior_name)) continue;
      for (const auto& trial : fs::directory_iterator(behavior.path())) {
        if (!trial.is_directory()) continue;
        const std::string name = trial.path().filename().string();
        int number = 0;
        if (name.rfind("trial_", 0) != 0 || name.size() == 6 ||
            name.find_first_not_of("0123456789", 6) != std::string::npos ||
            (number = std::stoi(name.substr(6))) < 1) {
          skipped.push_back(trial.path().string() + ": not a trial_<k> folder (k >= 1), ignored");
          continue;
        }
        trials.push_back({object.path().filename().string(), behavior_name, number, trial.path()});
      }
    }
  }
  std::sort(trials.begin(), trials.end(), [](const Trial& a, const Trial& b) {
    return std::tie(a.behavior, a.object, a.number) < std::tie(b.behavior, b.object, b.number);
  });
  return trials;
}

fs::path FirstExisting(const fs::path& dir, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    if (fs::is_regular_file(dir / name)) return dir / name;
  }
  return {};
}

// The input files of one modality in a trial (empty when the trial lacks it).
std::vector<fs::path> ModalityInputs(const Trial& trial, Modality modality) {
  switch (modality) {
    case Modality::kColor:
    case Modality::kSurf:
      return FrameInputFiles(trial.dir);
    case Modality::kFlow: {
      auto files = FrameInputFiles(trial.dir);
      if (files.size() == 1 && files[0].parent_path().filename() == "frames") return {};
      return files;
    }
    case Modality::kAudio:
    case Modality::kVibro: {
      const bool audio = modality == Modality::kAudio;
      fs::path file = audio ? FirstExisting(trial.dir, {"audio.wav", "audio.csv"})
                            : FirstExisting(trial.dir, {"vibro.csv", "vibro.wav"});
      if (file.empty()) return {};
      return {file};
    }
    case Modality::kHaptics: {
      fs::path file = FirstExisting(trial.dir, {"haptics.csv"});
      return file.empty() ? std::vector<fs::path>{} : std::vector<fs::path>{file};
    }
    case Modality::kFingers: {
      fs::path file = FirstExisting(trial.dir, {"fingers.csv"});
      return file.empty() ? std::vector<fs::path>{} : std::vector<fs::path>{file};
    }
    case Modality::kShape: {
      fs::path file = FirstExisting(trial.dir, {"cloud.pcd"});
      return file.empty() ? std::vector<fs::path>{} : std::vector<fs::path>{file};
    }
  }
  return {};
}

const char* ExpectedFiles(Modality modality) {
  switch (modality) {
    case Modality::kColor:
    case Modality::kSurf:
      return "video.avi or frames/*.png";
    case Modality::kFlow:
      return "video.avi or at least 2 frames/*.png";
    case Modality::kAudio:
      return "audio.wav or audio.csv";
    case Modality::kVibro:
      return "vibro.csv or vibro.wav";
    case Modality::kHaptics:
      return "haptics.csv";
    case Modality::kFingers:
      return "fingers.csv";
    case Modality::kShape:
      return "cloud.pcd";
  }
  return "";
}

// A background image (the scene without the object): in the trial, its behavior, its object
// or the recordings folder, the nearest first.
fs::path BackgroundFile(const Trial& trial) {
  const fs::path behavior = trial.dir.parent_path(), object = behavior.parent_path();
  for (const fs::path& dir : {trial.dir, behavior, object, object.parent_path()}) {
    fs::path file = FirstExisting(dir, {"background.png", "background.jpg"});
    if (!file.empty()) return file;
  }
  return {};
}

fs::path CameraSource(const std::vector<fs::path>& inputs) {
  if (inputs.size() == 1 && inputs[0].parent_path().filename() != "frames") return inputs[0];
  return inputs.front().parent_path();
}

// Version of each extractor's algorithm: bump it when a change alters its output, so cached
// results of the old code are not reused.
int AlgorithmVersion(Modality modality) {
  switch (modality) {
    case Modality::kColor:
      return 2;  // opened foreground mask
    case Modality::kSurf:
      return 2;  // keypoints on object pixels
    case Modality::kAudio:
    case Modality::kVibro:
      return 2;  // per-channel spectra, mean removed, log of pooled |X|
    case Modality::kFingers:
      return 2;  // final positions by default
    default:
      return 1;
  }
}

std::string ExtractorText(const ExtractOptions& o, Modality modality) {
  std::ostringstream t;
  t << ModalityName(modality) << " v" << AlgorithmVersion(modality) << ' ';
  switch (modality) {
    case Modality::kColor:
      t << "bins=" << o.color.bins_per_channel << " threshold=" << o.color.foreground_threshold
        << " open=" << o.color.open_radius << " frames=" << o.color_max_frames;
      break;
    case Modality::kSurf:
      t << "hessian=" << o.surf.hessian_threshold << " octaves=" << o.surf.num_octaves
        << " intervals=" << o.surf.num_intervals << " extended=" << o.surf.extended
        << " upright=" << o.surf.upright << " max_keypoints=" << o.surf.max_keypoints
        << " frames=" << o.surf_max_frames
        << " pooling=" << (o.surf_pooling == SurfPooling::kMean ? "mean" : "descriptors")
        << " object_only=" << o.surf_on_object_only << " threshold=" << o.color.foreground_threshold
        << " open=" << o.color.open_radius;
      break;
    case Modality::kFlow:
      t << "directions=" << o.flow.num_directions << " max_width=" << o.flow.max_width
        << " scale=" << o.flow.pyramid_scale << " levels=" << o.flow.levels
        << " window=" << o.flow.window_size << " iterations=" << o.flow.iterations
        << " frames=" << o.flow_max_frames;
      break;
    case Modality::kAudio:
    case Modality::kVibro: {
      const auto& a = modality == Modality::kAudio ? o.audio : o.vibro;
      t << "window=" << a.window_size << " hop=" << a.hop_size << " T=" << a.time_bins
        << " F=" << a.frequency_bins;
      break;
    }
    case Modality::kHaptics:
      t << "bins=" << o.haptic_time_bins << " joints=" << o.num_joints;
      break;
    case Modality::kFingers:
      t << "summary=" << (o.finger_summary == FingerSummaryKind::kFinal ? "final" : "full");
      break;
    case Modality::kShape:
      t << "normal_k=" << o.shape.normal_neighbors << " feature_k=" << o.shape.feature_neighbors
        << " max_points=" << o.shape.max_points << " seed=" << o.shape.seed;
      break;
  }
  return t.str();
}

DescriptorSet SurfDescriptors(const std::vector<Image>& frames, const SurfOptions& options,
                              const Image* background, const ColorHistogramOptions& masking) {
  DescriptorSet set;
  set.width = options.extended ? 128 : 64;
  for (const Image& frame : frames) {
    std::optional<Image> mask;
    if (background != nullptr)
      mask = ForegroundMask(frame, *background, masking.foreground_threshold, masking.open_radius);
    const SurfFeatures features = DetectAndDescribeSurf(frame, options, mask ? &*mask : nullptr);
    set.values.insert(set.values.end(), features.descriptors.begin(), features.descriptors.end());
  }
  return set;
}

CachedTrial Compute(const ExtractOptions& o, Modality modality, const std::vector<fs::path>& inputs,
                    const fs::path& background) {
  CachedTrial result;
  switch (modality) {
    case Modality::kColor: {
      const auto frames = ReadFrames(CameraSource(inputs), o.color_max_frames);
      std::optional<Image> back;
      if (!background.empty()) back = ReadImage(background);
      result.values = ColorHistogram(frames, back ? &*back : nullptr, o.color).histogram;
      break;
    }
    case Modality::kSurf: {
      const auto frames = ReadFrames(CameraSource(inputs), o.surf_max_frames);
      std::optional<Image> back;
      if (!background.empty()) back = ReadImage(background);
      DescriptorSet set = SurfDescriptors(frames, o.surf, back ? &*back : nullptr, o.color);
      if (o.surf_pooling == SurfPooling::kMean) {
        result.values = MeanDescriptor(set);
      } else {
        result.descriptors = std::move(set);
        result.has_descriptors = true;
      }
      break;
    }
    case Modality::kFlow: {
      const auto frames = ReadFrames(CameraSource(inputs), o.flow_max_frames);
      result.values = OpticalFlowSummary(frames, o.flow);
      break;
    }
    case Modality::kAudio:
      result.values = AudioSpectrum(ReadSignal(inputs[0]), o.audio);
      break;
    case Modality::kVibro:
      result.values = AudioSpectrum(ReadSignal(inputs[0]), o.vibro);
      break;
    case Modality::kHaptics:
      result.values = TemporalBins(ReadTimeSeries(inputs[0], o.num_joints), o.haptic_time_bins);
      break;
    case Modality::kFingers:
      result.values = FingerSummary(ReadTimeSeries(inputs[0]), o.finger_summary);
      break;
    case Modality::kShape:
      result.values = FpfhShape(ReadPointCloud(inputs[0]), o.shape);
      break;
  }
  return result;
}

// Error line naming the file: messages of our readers already start with the path.
std::string ErrorLine(const std::vector<fs::path>& inputs, const fs::path& trial_dir,
                      const std::string& message) {
  for (const auto& input : inputs) {
    if (message.rfind(input.string(), 0) == 0) return message;
  }
  if (message.rfind(trial_dir.string(), 0) == 0) return message;
  const fs::path named =
      inputs.size() == 1 ? inputs[0] : (inputs.empty() ? trial_dir : inputs[0].parent_path());
  return named.string() + ": " + message;
}

struct ContextRows {
  std::vector<std::pair<const Trial*, CachedTrial>> rows;
  int failures = 0;
};

// One (trial, modality) result: taken from the cache, or computed.
struct Task {
  const Trial* trial = nullptr;
  Modality modality = Modality::kColor;
  std::string context, fingerprint, error;
  std::vector<fs::path> inputs;
  fs::path background, cache_file;
  std::optional<CachedTrial> result;
  bool computed = false;
};

void ValidateOptions(const ExtractOptions& options) {
  options.color.Validate();
  options.surf.Validate();
  options.flow.Validate();
  options.audio.Validate();
  options.vibro.Validate();
  options.shape.Validate();
  if (options.surf_pooling == SurfPooling::kBagOfWords) options.codebook.Validate();
  if (options.haptic_time_bins < 1)
    throw std::invalid_argument("ExtractOptions::haptic_time_bins must be >= 1");
}

// Which (behavior, modality) contexts exist: any trial of the behavior has the modality.
std::map<std::string, std::set<Modality>> PresentContexts(const ExtractOptions& options,
                                                          const std::vector<Trial>& trials) {
  std::map<std::string, std::set<Modality>> present;
  for (const Trial& trial : trials) {
    for (Modality m : options.modalities) {
      if (!ModalityInputs(trial, m).empty()) present[trial.behavior].insert(m);
    }
  }
  return present;
}

// One task per (trial, modality) of a present context, its result from the cache when the
// fingerprint matches; a trial without the modality's input is a skip line.
std::vector<Task> PlanTasks(const ExtractOptions& options, const std::vector<Trial>& trials,
                            const std::map<std::string, std::set<Modality>>& present,
                            ExtractReport* report) {
  std::vector<Task> tasks;
  const fs::path cache_root = options.out_dir / "extract_cache";
  for (const Trial& trial : trials) {
    const auto contexts = present.find(trial.behavior);
    if (contexts == present.end()) continue;
    for (Modality m : contexts->second) {
      Task task;
      task.trial = &trial;
      task.modality = m;
      task.context = trial.behavior + "_" + ModalityName(m);
      task.inputs = ModalityInputs(trial, m);
      if (task.inputs.empty()) {
        report->skipped.push_back(trial.dir.string() + ": no " + ModalityName(m) + " input (" +
                                  ExpectedFiles(m) + "), trial left out of features/" +
                                  task.context + ".csv");
        continue;
      }
      const bool masked =
          m == Modality::kColor || (m == Modality::kSurf && options.surf_on_object_only);
      if (masked) task.background = BackgroundFile(trial);
      std::vector<fs::path> fingerprinted = task.inputs;
      if (!task.background.empty()) fingerprinted.push_back(task.background);
      task.fingerprint = Fingerprint(fingerprinted, ExtractorText(options, m));
      task.cache_file = cache_root / task.context / trial.object /
                        ("trial_" + std::to_string(trial.number) + ".csv");
      if (options.use_cache) task.result = LoadCachedTrial(task.cache_file, task.fingerprint);
      if (task.result) ++report->num_cached;
      tasks.push_back(std::move(task));
    }
  }
  return tasks;
}

// Computes (and caches) every task without a result, in parallel; a failure is the task's
// error line. Progress counts trials, each done when its last task is.
void ComputeTasks(const ExtractOptions& options, std::vector<Task>* tasks,
                  const ExtractProgress& progress, ExtractReport* report) {
  std::vector<Task*> to_compute;
  for (Task& task : *tasks) {
    if (!task.result) to_compute.push_back(&task);
  }
  std::map<const Trial*, int> remaining;  // a trial is done when its count reaches 0
  for (const Task* task : to_compute) ++remaining[task->trial];
  const int trials_to_compute = static_cast<int>(remaining.size());
  report->num_trials_computed = trials_to_compute;
  if (progress) progress(options.recordings_dir, 0, trials_to_compute);
  std::mutex progress_mutex;
  int done = 0;
  RunParallel(to_compute.size(), options.num_threads, [&](std::size_t i) {
    Task& task = *to_compute[i];
    task.computed = true;
    try {
      CachedTrial result = Compute(options, task.modality, task.inputs, task.background);
      StoreCachedTrial(task.cache_file, task.fingerprint, result);
      task.result = std::move(result);
    } catch (const std::exception& error) {
      task.error =
          ErrorLine(task.inputs, task.trial->dir, error.what()) + " (" + task.context + ")";
    }
    std::lock_guard<std::mutex> lock(progress_mutex);
    if (--remaining[task.trial] > 0) return;
    ++done;
    if (progress) progress(task.trial->dir, done, trials_to_compute);
  });
}

// The results per context "<behavior>_<modality>", in trial order; failed tasks counted.
std::map<std::string, ContextRows> GatherContexts(std::vector<Task>* tasks, ExtractReport* report) {
  std::map<std::string, ContextRows> contexts;
  for (Task& task : *tasks) {
    ContextRows& rows = contexts[task.context];
    if (!task.result) {
      report->errors.push_back(task.error);
      ++rows.failures;
      continue;
    }
    if (task.computed) ++report->num_computed;
    rows.rows.emplace_back(task.trial, std::move(*task.result));
  }
  return contexts;
}

// Bag of words: a codebook fitted on the chosen objects' descriptors, then each trial's
// histogram of words as its values.
void PoolBagOfWords(const ExtractOptions& options, const fs::path& file, ContextRows* rows,
                    ExtractReport* report) {
  const std::set<std::string> chosen(options.codebook_objects.begin(),
                                     options.codebook_objects.end());
  std::vector<DescriptorSet> training;
  for (const auto& [trial, result] : rows->rows) {
    if (chosen.empty() || chosen.contains(trial->object)) training.push_back(result.descriptors);
  }
  try {
    const DescriptorSet codebook = FitCodebook(training, options.codebook);
    for (auto& [trial, result] : rows->rows)
      result.values = BagOfWords(result.descriptors, codebook);
  } catch (const std::exception& error) {
    report->errors.push_back(file.string() + ": bag of words: " + error.what());
    ++rows->failures;
  }
}

// A features/<context>.csv of an earlier run that this run does not write: removed, so that
// no stale table is read as this run's.
void RemoveOlderTable(const fs::path& file, ExtractReport* report) {
  if (!fs::exists(file)) return;
  fs::remove(file);
  report->removed.push_back(file.string());
}

// Writes features/<context>.csv, or, with a failed trial or no rows, removes an older copy.
void WriteContextTable(const ExtractOptions& options, const std::string& context, ContextRows* rows,
                       ExtractReport* report) {
  const fs::path file = options.out_dir / "features" / (context + ".csv");
  if (rows->failures == 0 && options.surf_pooling == SurfPooling::kBagOfWords &&
      context.size() > 5 && context.ends_with("_surf")) {
    PoolBagOfWords(options, file, rows, report);
  }
  FeatureTable table;
  for (const auto& [trial, result] : rows->rows) {
    if (rows->failures > 0) break;
    try {
      table.AddRow(trial->object, trial->number, result.values);
    } catch (const std::invalid_argument&) {
      report->errors.push_back(trial->dir.string() + ": " + context + " has " +
                               std::to_string(result.values.size()) +
                               " values, other trials have " + std::to_string(table.num_features));
      ++rows->failures;
    }
  }
  if (rows->failures > 0 || table.num_rows() == 0) {
    RemoveOlderTable(file, report);
    if (rows->failures > 0) {
      report->errors.push_back(file.string() + ": not written (" + std::to_string(rows->failures) +
                               " failed trial" + (rows->failures == 1 ? "" : "s") + ")");
    }
    return;
  }
  WriteFeatureTable(file, table);
  report->written.push_back(file);
}

// True if every pixel counted fell in a gray bin (r = g = b levels) of a B x B x B histogram.
bool IsGrayHistogram(const std::vector<double>& histogram, int bins) {
  const std::size_t b = static_cast<std::size_t>(bins);
  if (histogram.size() != b * b * b) return false;
  for (std::size_t k = 0; k < histogram.size(); ++k) {
    const std::size_t red = k / (b * b), green = k / b % b, blue = k % b;
    if (histogram[k] != 0 && (red != green || green != blue)) return false;
  }
  return true;
}

// With skip_gray_color, a colour context whose trials all have gray histograms gets no table
// (an older one is removed) and a skip line saying why; true if so.
bool SkipGrayColor(const ExtractOptions& options, const std::string& context,
                   const ContextRows& rows, ExtractReport* report) {
  if (!options.skip_gray_color || options.color.bins_per_channel < 2 || rows.failures > 0 ||
      rows.rows.empty() || !context.ends_with("_color")) {
    return false;
  }
  for (const auto& [trial, result] : rows.rows) {
    if (!IsGrayHistogram(result.values, options.color.bins_per_channel)) return false;
  }
  const fs::path file = options.out_dir / "features" / (context + ".csv");
  RemoveOlderTable(file, report);
  const std::string& behavior = rows.rows.front().first->behavior;
  report->skipped.push_back(file.string() + ": not written: the frames of " + behavior +
                            " are gray in all " + std::to_string(rows.rows.size()) + " trial" +
                            (rows.rows.size() == 1 ? "" : "s") +
                            " (a monochrome camera; --modalities with color extracts it anyway)");
  return true;
}

// recordings/labels.csv, checked, as out_dir/labels.csv.
void CopyLabels(const ExtractOptions& options, ExtractReport* report) {
  const fs::path labels = options.recordings_dir / "labels.csv";
  if (!fs::is_regular_file(labels)) {
    report->skipped.push_back(labels.string() + ": absent, no labels.csv written");
    return;
  }
  try {
    WriteLabelTable(options.out_dir / "labels.csv", ReadLabelTable(labels));
    report->written.push_back(options.out_dir / "labels.csv");
  } catch (const std::exception& error) {
    report->errors.push_back(error.what());
  }
}

}  // namespace

const char* ModalityName(Modality modality) {
  switch (modality) {
    case Modality::kColor:
      return "color";
    case Modality::kSurf:
      return "surf";
    case Modality::kFlow:
      return "flow";
    case Modality::kAudio:
      return "audio";
    case Modality::kVibro:
      return "vibro";
    case Modality::kHaptics:
      return "haptics";
    case Modality::kFingers:
      return "fingers";
    case Modality::kShape:
      return "shape";
  }
  return "";
}

Modality ModalityFromString(const std::string& name) {
  for (Modality m : kModalities) {
    if (name == ModalityName(m)) return m;
  }
  throw std::invalid_argument(
      "unknown modality '" + name +
      "' (known: color, surf, flow, audio, vibro, haptics, fingers, shape)");
}

std::vector<Modality> AllModalities() { return {std::begin(kModalities), std::end(kModalities)}; }

ExtractReport ExtractRecordings(const ExtractOptions& options, const ExtractProgress& progress) {
  ValidateOptions(options);
  ExtractReport report;
  const std::vector<Trial> trials = FindTrials(options, report.skipped);
  if (trials.empty())
    throw std::runtime_error(options.recordings_dir.string() +
                             ": no <object>/<behavior>/trial_<k>/ folders");
  report.num_trials = static_cast<int>(trials.size());
  std::vector<Task> tasks = PlanTasks(options, trials, PresentContexts(options, trials), &report);
  ComputeTasks(options, &tasks, progress, &report);
  for (auto& [context, rows] : GatherContexts(&tasks, &report)) {
    if (!SkipGrayColor(options, context, rows, &report))
      WriteContextTable(options, context, &rows, &report);
  }
  CopyLabels(options, &report);
  return report;
}

}  // namespace onral::extract
