#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace onral::session {

/// Where a recorded trial sits in the layout of data/recording_layout.md.
struct TrialKey {
  std::string object, behavior;
  int trial = 0;
};

/// Reads <object>/<behavior>/trial_<k> off the end of `trial_dir`.
/// @throws InputError naming the folder when it is missing or not so named.
TrialKey ParseTrialDir(const std::filesystem::path& trial_dir);

/// The features of one trial, per modality of its behavior (empty: the trial lacks it).
struct TrialFeatures {
  std::vector<std::vector<double>> rows;
};

/// Extracts `modalities` of the trial in `trial_dir` through the extract stage's per-trial
/// cache in `work_dir`/extract_cache, with the extract stage's default options (those the
/// dataset's features were extracted with). The trial is seen through a folder of links in
/// `work_dir`, with the nearest background image of its own tree. `widths` are the dataset's:
/// a modality extracted to another width is an error. @throws InputError naming the trial's
/// file and what is wrong.
TrialFeatures ExtractTrial(const std::filesystem::path& trial_dir, const TrialKey& key,
                           const std::vector<std::string>& modalities,
                           const std::vector<std::size_t>& widths,
                           const std::filesystem::path& work_dir, int num_threads);

}  // namespace onral::session
