#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "learn/dataset.h"

namespace onral::session {

/// The instances a session learns from: a learned dataset folder's, then those labels added.
/// Attributes: the slots a query asks about; behaviors with a role: the actions, as the loop's.
class LiveDataset {
 public:
  /// Loads a learned dataset folder; `costs` (the loop's, by name or role) must price each
  /// acting behavior. @throws InputError naming the folder, file or behavior.
  LiveDataset(const std::filesystem::path& dir, const std::map<std::string, double>& costs);

  /// Adds a journal record's instance, or only its labels when that (behavior, object, trial)
  /// is there. @throws InputError naming `journal` on an unknown behavior or attribute.
  void Apply(const nlohmann::json& record, const std::filesystem::path& journal);

  /// IE's delta "auto": 1 + the most instances of one acting behavior.
  double AutoDelta() const;

  const learn::Dataset& dataset() const { return dataset_; }
  const std::vector<std::string>& attributes() const { return attributes_; }
  const std::vector<int>& attribute_indices() const { return attribute_indices_; }
  const std::vector<std::string>& behaviors() const { return behaviors_; }
  /// The recorded data of POMDP behavior `behavior`.
  const learn::BehaviorData& recorded(int behavior) const {
    return dataset_.behaviors[recorded_behavior_[behavior]];
  }

 private:
  learn::Dataset dataset_;
  std::vector<std::string> attributes_;         // attributes.txt: the slots
  std::vector<int> attribute_indices_;          // slot -> dataset attribute
  std::vector<std::string> behaviors_;          // POMDP behavior order (as the loop's)
  std::vector<std::size_t> recorded_behavior_;  // POMDP behavior -> dataset behavior
  // (dataset behavior, object, trial) -> instance, so a trial is never added twice.
  std::map<std::tuple<std::size_t, std::string, int>, std::size_t> instance_of_;
};

}  // namespace onral::session
