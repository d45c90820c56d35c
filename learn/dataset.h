#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace onral::learn {

/// The trials of one behavior: one instance per performed trial, with the features of each of
/// the behavior's modalities (contexts) and what the learner knows of each attribute's value.
/// Instances are appended when the robot performs the behavior again (the On-RAL loop).
struct BehaviorData {
  std::string behavior;
  std::vector<std::string> modalities;             // context m is behavior + "_" + modalities[m]
  std::vector<std::size_t> widths;                 // feature width of each modality
  std::vector<std::string> object;                 // object of instance i
  std::vector<int> trial;                          // recorded trial of instance i
  std::vector<std::vector<double>> values;         // [m]: instances x widths[m], row-major
  std::vector<std::vector<std::uint8_t>> present;  // [m][i]: instance i has modality m
  // [a][i]: label of attribute a for instance i: -1 unknown, 0 false, 1 true.
  std::vector<std::vector<std::int8_t>> labels;

  std::size_t num_instances() const { return object.size(); }
  std::string context(std::size_t m) const { return behavior + "_" + modalities[m]; }
  std::span<const double> row(std::size_t m, std::size_t i) const {
    return {values[m].data() + i * widths[m], widths[m]};
  }
};

/// Everything learn trains on: the attributes and, per behavior, its instances.
struct Dataset {
  std::vector<std::string> attributes;
  std::vector<BehaviorData> behaviors;

  int AttributeIndex(const std::string& attribute) const;  // -1 if absent
  int BehaviorIndex(const std::string& behavior) const;    // -1 if absent
  /// Number of instances of `behavior` labeled for attribute `a` (IE's count, Eq. 5).
  int NumLabeled(std::size_t b, std::size_t a) const;
};

/// Reads every `<behavior>_<modality>.csv` of `features_dir` and `labels_path`. Instances of
/// a behavior are the (object, trial) pairs of any of its contexts; a context without that
/// trial marks it absent. An object's label applies to all of its instances; objects not in
/// the labels are unknown for every attribute. @throws onral::InputError naming the file.
Dataset LoadDataset(const std::filesystem::path& features_dir,
                    const std::filesystem::path& labels_path);

/// Appends one performed trial: `rows[m]` are the features of modality m (empty span: absent),
/// `labels[a]` in {-1, 0, 1}. Returns the new instance's index.
/// @throws std::invalid_argument on a width mismatch.
std::size_t AddInstance(BehaviorData* behavior, const std::string& object, int trial,
                        const std::vector<std::span<const double>>& rows,
                        const std::vector<std::int8_t>& labels);

/// Splits "<behavior>_<modality>" at the first underscore (behavior names have none).
bool SplitContextName(const std::string& context, std::string* behavior, std::string* modality);

}  // namespace onral::learn
