#pragma once

#include <cstdint>
#include <map>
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

/// Seed of an independent random stream: a SplitMix64 mix of (seed, stream, index), so trials
/// can run in any order or thread and still draw the same numbers.
std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);

}  // namespace onral::plan
