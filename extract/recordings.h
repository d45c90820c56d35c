#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "extract/audio_spectrum.h"
#include "extract/color_histogram.h"
#include "extract/fpfh_shape.h"
#include "extract/optical_flow.h"
#include "extract/surf.h"
#include "extract/time_series.h"
#include "extract/visual_words.h"

namespace onral::extract {

/// The modalities extract knows, named as in the feature files (`<behavior>_<modality>.csv`).
enum class Modality { kColor, kSurf, kFlow, kAudio, kVibro, kHaptics, kFingers, kShape };
const char* ModalityName(Modality modality);
/// @throws std::invalid_argument listing the known names.
Modality ModalityFromString(const std::string& name);
std::vector<Modality> AllModalities();

enum class SurfPooling { kMean, kBagOfWords };

/// Options of ExtractRecordings(). Defaults give CY101's feature widths.
struct ExtractOptions {
  std::filesystem::path recordings_dir;  // recordings/<object>/<behavior>/trial_<k>/
  std::filesystem::path out_dir;         // features/, labels.csv, extract_cache/
  std::vector<Modality> modalities = AllModalities();
  /// Colour is left out (a skip line) for a behavior whose colour histograms all lie in the
  /// gray bins (r = g = b levels): every frame read was gray, as from a monochrome camera,
  /// and its colour table would be a gray-level histogram. onral-extract sets it when
  /// --modalities is not given; a list that names color gets colour everywhere.
  bool skip_gray_color = false;
  std::vector<std::string> behaviors;  // only these (empty = all found)
  bool use_cache = true;
  int num_threads = 0;  // trials extracted at once (0 = hardware threads)

  ColorHistogramOptions color;
  int color_max_frames = 30;  // evenly spaced frames per trial (0 = all)
  SurfOptions surf;
  int surf_max_frames = 3;
  bool surf_on_object_only = true;  // with a background image: keypoints on object pixels only
  SurfPooling surf_pooling = SurfPooling::kMean;
  CodebookOptions codebook;                   // bag of words only
  std::vector<std::string> codebook_objects;  // objects the codebook is fitted on (empty = all)
  OpticalFlowOptions flow;
  int flow_max_frames = 0;
  AudioSpectrumOptions audio;
  AudioSpectrumOptions vibro;
  int haptic_time_bins = 10;
  int num_joints = 0;  // required haptics channels (0 = whatever the file has)
  FingerSummaryKind finger_summary = FingerSummaryKind::kFinal;
  FpfhShapeOptions shape;
};

struct ExtractReport {
  std::vector<std::filesystem::path> written;  // feature files (and labels.csv)
  std::vector<std::string> errors;             // one line each, naming the file
  std::vector<std::string> skipped;            // e.g. a trial without a modality
  std::vector<std::string> removed;            // stale feature files of failed contexts
  int num_trials = 0;
  int num_trials_computed = 0;  // trials with at least one result computed
  int num_computed = 0;         // (trial, modality) results computed
  int num_cached = 0;           // ... taken from the cache
  bool ok() const { return errors.empty(); }
};

/// Progress in trials: called once with done = 0 before any work, then each time the last
/// result to compute of a trial is done, with that trial's folder, the trials done and the
/// trials with something to compute (trials wholly in the cache are not counted). Calls are
/// serialised.
using ExtractProgress =
    std::function<void(const std::filesystem::path& trial_dir, int done, int total)>;

/// Walks the recordings, extracts every (behavior, modality) present and writes
/// out_dir/features/<behavior>_<modality>.csv and out_dir/labels.csv (from recordings/labels.csv).
/// Bad input of one trial is an error line in the report; the other trials go on, and a
/// feature file with a failed trial is not written (an older one is removed).
/// @throws std::runtime_error if recordings_dir is not a folder or holds no trial.
ExtractReport ExtractRecordings(const ExtractOptions& options,
                                const ExtractProgress& progress = {});

}  // namespace onral::extract
