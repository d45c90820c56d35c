#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace onral::learn {

/// One row of Theta (paper Eq. 3): the cross-validated 2x2 confusion matrix of the
/// behavior-level (fused) classifier of `attribute` under `behavior`. The counts are
/// add-one smoothed (raw count + 1), so no probability derived from them is 0 or 1.
struct ObservationModelEntry {
  std::string attribute;
  std::string behavior;
  double tp = 1, fp = 1, fn = 1, tn = 1;  // smoothed counts: truth x prediction
  double kappa = 0;                       // Cohen's kappa of the raw (unsmoothed) counts
  int n_labeled = 0;  // labeled instances of the attribute in the behavior's contexts (IE, Eq. 5)

  /// P(observe z | true value y), Theta(y, z), from the smoothed counts.
  double Probability(bool y, bool z) const {
    if (y) return (z ? tp : fn) / (tp + fn);
    return (z ? fp : tn) / (fp + tn);
  }
};

/// Theta for every (attribute, behavior) pair learn could evaluate. On disk:
/// `observation_model.csv`, header `attribute,behavior,tp,fp,fn,tn,kappa,n_labeled`.
struct ObservationModel {
  std::vector<ObservationModelEntry> entries;

  /// The entry of (attribute, behavior), or nullptr.
  const ObservationModelEntry* Find(const std::string& attribute,
                                    const std::string& behavior) const;
  std::vector<std::string> Behaviors() const;   // in first-seen order
  std::vector<std::string> Attributes() const;  // in first-seen order
};

/// The file `onral-learn run` writes last, atomically, in the dataset folder once all of its
/// outputs are in place; a run removes it before writing anything. One output a line.
inline constexpr const char kLearnCompleteFile[] = "learn_complete";

/// True if `dir` is a folder onral-learn run works in (features/ and labels.csv, or cv/).
bool IsLearnFolder(const std::filesystem::path& dir);
/// Refuses the outputs of an unfinished run: for a learn folder without kLearnCompleteFile,
/// or (with `output`, e.g. "models/") one whose last run did not write `output`.
/// Other folders (a hand-written Theta) pass. @throws onral::InputError naming the folder.
void CheckLearnComplete(const std::filesystem::path& dir, const std::string& output = "");

/// Checks the file's folder with CheckLearnComplete().
/// @throws onral::InputError naming file, line and field (counts must be > 0).
ObservationModel ReadObservationModel(const std::filesystem::path& path);
/// Writes atomically with full precision.
void WriteObservationModel(const std::filesystem::path& path, const ObservationModel& model);

}  // namespace onral::learn
