#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "learn/dataset.h"
#include "learn/models.h"

namespace onral::plan {

/// The recorded trials the loop draws from: for every behavior of `recorded`, the instances of
/// each object. Built once per run from the published dataset (every trial, every label).
struct TrialLibrary {
  const learn::Dataset* recorded = nullptr;
  /// instances[b][object]: indices of `recorded->behaviors[b]` instances of that object.
  std::vector<std::map<std::string, std::vector<std::size_t>>> instances;
  /// truth[object][a]: value of attribute a (-1 unknown), from the recorded labels.
  std::map<std::string, std::vector<std::int8_t>> truth;
};

/// Indexes `recorded` (which must outlive the library).
TrialLibrary BuildTrialLibrary(const learn::Dataset& recorded);

/// One performed behavior: the recorded instance drawn (-1: the object has no recorded trial
/// of that behavior, so nothing was sensed) and the features of each modality (empty: absent).
struct DrawnTrial {
  long instance = -1;
  std::vector<std::span<const double>> rows;
};

/// Draws one recorded trial of `object` under behavior `b`, uniformly, with `rng`.
DrawnTrial DrawTrial(const TrialLibrary& library, std::size_t b, const std::string& object,
                     std::mt19937_64* rng);

/// The observation of a drawn trial: bit i is the prediction of `classifiers[i]` (the current
/// fused classifier of the i-th queried attribute under the behavior performed).
int ObserveTrial(const std::vector<const learn::FusedClassifier*>& classifiers,
                 const DrawnTrial& trial);

/// Predictions of the current classifiers on recorded trials, each computed once per
/// (attribute slot, behavior, recorded instance) until Clear() drops the slot's (its
/// classifiers changed). Fill from any number of threads: a value depends on its key only.
class PredictionCache {
 public:
  /// `num_instances[b]`: recorded instances of behavior b.
  PredictionCache(std::size_t num_slots, const std::vector<std::size_t>& num_instances);
  void Clear(std::size_t slot);
  /// classifier.Predict(trial.rows), remembered under (slot, b, trial.instance).
  bool Predict(std::size_t slot, std::size_t b, const DrawnTrial& trial,
               const learn::FusedClassifier& classifier) const;

 private:
  static constexpr std::int8_t kUnknown = -1;
  std::vector<std::size_t> num_instances_;
  // [slot][b][instance]: 0, 1 or kUnknown.
  std::vector<std::vector<std::unique_ptr<std::atomic<std::int8_t>[]>>> values_;
};

/// Seed of an independent random stream: a SplitMix64 mix of (seed, stream, index), so trials
/// can run in any order or thread and still draw the same numbers.
std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);

}  // namespace onral::plan
