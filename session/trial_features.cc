#include "session/trial_features.h"

#include <system_error>

#include "common/csv.h"
#include "extract/feature_table.h"
#include "extract/recordings.h"

namespace onral::session {
namespace fs = std::filesystem;

TrialKey ParseTrialDir(const fs::path& trial_dir) {
  std::error_code error;
  if (!fs::is_directory(trial_dir, error))
    throw InputError(trial_dir.string() + ": no such trial folder");
  const fs::path dir = fs::absolute(trial_dir).lexically_normal();
  const fs::path clean = dir.filename().empty() ? dir.parent_path() : dir;
  TrialKey key;
  const std::string name = clean.filename().string();
  if (name.rfind("trial_", 0) != 0 || name.size() == 6 || name.size() > 10 ||
      name.find_first_not_of("0123456789", 6) != std::string::npos ||
      (key.trial = std::stoi(name.substr(6))) < 1) {
    throw InputError(trial_dir.string() +
                     ": expected a folder <object>/<behavior>/trial_<k> (k >= 1)");
  }
  key.behavior = clean.parent_path().filename().string();
  key.object = clean.parent_path().parent_path().filename().string();
  if (key.behavior.empty() || key.object.empty()) {
    throw InputError(trial_dir.string() +
                     ": expected a folder <object>/<behavior>/trial_<k> (k >= 1)");
  }
  return key;
}

TrialFeatures ExtractTrial(const fs::path& trial_dir, const TrialKey& key,
                           const std::vector<std::string>& modalities,
                           const std::vector<std::size_t>& widths, const fs::path& work_dir,
                           int num_threads) {
  extract::ExtractOptions options;
  options.modalities.clear();
  for (const auto& name : modalities) {
    try {
      options.modalities.push_back(extract::ModalityFromString(name));
    } catch (const std::invalid_argument&) {
      throw InputError(trial_dir.string() + ": the dataset's context " + key.behavior + "_" + name +
                       " is not one extract computes from recordings");
    }
  }
  // A view holding only this trial: extraction then walks one trial whatever the robot's
  // recordings folder holds, and the cache (keyed by object, trial and file stamps) is shared.
  const fs::path view = work_dir / "view";
  fs::remove_all(view);
  fs::remove_all(work_dir / "features");
  const fs::path source = fs::absolute(trial_dir).lexically_normal();
  const fs::path behavior_dir = view / key.object / key.behavior;
  fs::create_directories(behavior_dir);
  fs::create_directory_symlink(source, behavior_dir / ("trial_" + std::to_string(key.trial)));
  // The nearest background above the trial (its own is seen through the link).
  const fs::path real_behavior = source.parent_path(), real_object = real_behavior.parent_path();
  const std::pair<fs::path, fs::path> levels[] = {{real_behavior, behavior_dir},
                                                  {real_object, view / key.object},
                                                  {real_object.parent_path(), view}};
  bool linked = false;
  for (const auto& [real, seen] : levels) {
    for (const char* name : {"background.png", "background.jpg"}) {
      std::error_code error;
      if (!linked && fs::is_regular_file(real / name, error)) {
        fs::create_symlink(real / name, seen / name);
        linked = true;
      }
    }
  }
  options.recordings_dir = view;
  options.out_dir = work_dir;
  options.behaviors = {key.behavior};
  options.num_threads = num_threads;
  const extract::ExtractReport report = extract::ExtractRecordings(options);
  if (!report.errors.empty()) throw InputError(report.errors.front());
  TrialFeatures features;
  features.rows.resize(modalities.size());
  for (std::size_t m = 0; m < modalities.size(); ++m) {
    const fs::path file = work_dir / "features" / (key.behavior + "_" + modalities[m] + ".csv");
    std::error_code error;
    if (!fs::is_regular_file(file, error)) continue;  // the trial lacks this modality
    const extract::FeatureTable table = extract::ReadFeatureTable(file);
    fs::remove(file);
    if (table.num_rows() != 1) continue;
    if (table.num_features != widths[m]) {
      throw InputError(trial_dir.string() + ": " + key.behavior + "_" + modalities[m] + " has " +
                       std::to_string(table.num_features) + " features, the dataset's have " +
                       std::to_string(widths[m]));
    }
    features.rows[m].assign(table.values.begin(), table.values.end());
  }
  return features;
}

}  // namespace onral::session
