#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/models.h"

namespace onral::learn {

// A per-behavior cache of onral-learn's results (docs/learn.md, "Retraining"): a behavior
// whose instances (features), the labels of its objects for the scored attributes, the shared
// fold assignment and the learn options are unchanged reuses its cross-validation scores and
// its final models from the previous run. Files, in the cache folder (out/<dataset>/learn_cache/):
//   <behavior>.key          the hash of those inputs (32 hex digits)
//   <behavior>.cv.csv       its scores, first line "# key <hash>" (a stale file never matches)
//   <behavior>.trials.csv   object,trial of its instances (to report new trials)
//   models.csv              attribute,behavior,key of the models in models/ (written after them)

/// Hash of everything behavior `b`'s CV scores and models depend on.
std::string BehaviorKey(const Dataset& dataset, std::size_t b,
                        const std::vector<int>& attribute_indices,
                        const std::map<std::string, int>& folds, const LearnOptions& options);

/// What CrossValidateCached() did, per behavior, in dataset order.
struct BehaviorChange {
  std::string behavior;
  bool recomputed = false;
  std::vector<std::pair<std::string, int>> new_trials;      // (object, trial) not in the last run
  std::vector<std::pair<std::string, int>> removed_trials;  // in the last run, gone now
  bool had_cache = false;                                   // the cache knew the behavior
};

/// How the fold assignment compares with the last run's in the cache.
enum class FoldsComparison {
  kFirstRun,  // the cache holds no assignment: every behavior computed
  kUnchanged,
  kChanged,      // new or relabeled objects: every behavior recomputed
  kNotCompared,  // no cache used
};

struct CachedCrossValidation {
  CrossValidationResult cv;                 // equal to CrossValidate(dataset, attributes, options)
  std::vector<BehaviorChange> changes;      // per behavior of the dataset
  std::map<std::string, std::string> keys;  // behavior -> key
  bool folds_changed = false;               // the deal differs from the last run's (all recomputed)
  FoldsComparison folds = FoldsComparison::kUnchanged;
};

/// CrossValidate() with the cache in `cache_dir`: cross-validates only the behaviors whose key
/// changed (with the same shared fold assignment as the full run, so the results are
/// identical), takes the others from the cache, and updates the cache.
CachedCrossValidation CrossValidateCached(const Dataset& dataset,
                                          const std::vector<int>& attribute_indices,
                                          const LearnOptions& options,
                                          const std::filesystem::path& cache_dir,
                                          const ProgressCallback& progress = {});

/// What TrainModelsCached() did.
struct ModelReuse {
  std::vector<std::string> trained;  // behaviors trained
  std::vector<std::string> reused;   // behaviors whose models came from the previous models/
};

/// TrainModels() reusing, for each behavior whose key is unchanged, the models of the
/// previous run in `models_dir` (recorded in <cache_dir>/models.csv). Call
/// RecordModels() after the returned set is saved in place.
ModelSet TrainModelsCached(const Dataset& dataset, const std::vector<int>& attribute_indices,
                           const CachedCrossValidation& cv, const LearnOptions& options,
                           const std::filesystem::path& models_dir,
                           const std::filesystem::path& cache_dir, ModelReuse* reuse = nullptr);

/// Writes <cache_dir>/models.csv for `models` trained under `keys`.
void RecordModels(const ModelSet& models, const std::map<std::string, std::string>& keys,
                  const std::filesystem::path& cache_dir);

/// The text of learn_changes.txt: behaviors recomputed and reused, new trials per behavior.
std::string FormatLearnChanges(const CachedCrossValidation& cv, const ModelReuse* models);

}  // namespace onral::learn
