#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace onral::extract {

/// One context's features (a behavior x modality), one row per recorded trial: the contract
/// between extract and learn. On disk: `features/<behavior>_<modality>.csv`, header
/// `object,trial,f0,...,f<n-1>`, one row per (object, trial).
struct FeatureTable {
  std::vector<std::string> object;  // object of row i
  std::vector<int> trial;           // trial number of row i (1-based as recorded)
  std::size_t num_features = 0;
  std::vector<double> values;  // row-major, num_rows() x num_features

  std::size_t num_rows() const { return object.size(); }
  std::span<const double> row(std::size_t i) const {
    return {values.data() + i * num_features, num_features};
  }
  /// @throws std::invalid_argument if the width differs from num_features (set by the first row).
  void AddRow(const std::string& object_name, int trial_number, std::span<const double> features);
};

/// Reads a feature table, checking the header, every row's width, numbers and finiteness.
/// @throws onral::InputError naming file, line and field.
FeatureTable ReadFeatureTable(const std::filesystem::path& path);

/// Writes atomically (temporary name, then rename), full double precision.
void WriteFeatureTable(const std::filesystem::path& path, const FeatureTable& table);

/// Ground truth: attribute -> object -> value. Objects without a label for an attribute are
/// absent (unknown), never false. On disk: `labels.csv`, header `object,attribute,value`.
struct LabelTable {
  std::map<std::string, std::map<std::string, bool>> by_attribute;

  void Set(const std::string& object_name, const std::string& attribute, bool value) {
    by_attribute[attribute][object_name] = value;
  }
};

/// @throws onral::InputError naming file, line and field (value must be 0 or 1).
LabelTable ReadLabelTable(const std::filesystem::path& path);
/// Writes rows sorted by object then attribute, atomically.
void WriteLabelTable(const std::filesystem::path& path, const LabelTable& labels);

}  // namespace onral::extract
