#include "learn/dataset.h"

#include <algorithm>
#include <set>
#include <stdexcept>

#include "common/csv.h"
#include "extract/feature_table.h"

namespace onral::learn {

int Dataset::AttributeIndex(const std::string& attribute) const {
  auto it = std::find(attributes.begin(), attributes.end(), attribute);
  return it == attributes.end() ? -1 : static_cast<int>(it - attributes.begin());
}

int Dataset::BehaviorIndex(const std::string& behavior) const {
  for (std::size_t b = 0; b < behaviors.size(); ++b) {
    if (behaviors[b].behavior == behavior) return static_cast<int>(b);
  }
  return -1;
}

int Dataset::NumLabeled(std::size_t b, std::size_t a) const {
  const auto& labels = behaviors[b].labels[a];
  return static_cast<int>(
      std::count_if(labels.begin(), labels.end(), [](std::int8_t v) { return v >= 0; }));
}

bool SplitContextName(const std::string& context, std::string* behavior, std::string* modality) {
  const std::size_t at = context.find('_');
  if (at == std::string::npos || at == 0 || at + 1 == context.size()) return false;
  *behavior = context.substr(0, at);
  *modality = context.substr(at + 1);
  return true;
}

Dataset LoadDataset(const std::filesystem::path& features_dir,
                    const std::filesystem::path& labels_path) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(features_dir)) throw InputError(features_dir.string() + ": no such folder");
  const extract::LabelTable label_table = extract::ReadLabelTable(labels_path);
  Dataset dataset;
  for (const auto& [attribute, objects] : label_table.by_attribute)
    dataset.attributes.push_back(attribute);

  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(features_dir)) {
    if (entry.path().extension() != ".csv") continue;
    // A folder or device named like a context would silently drop that context's behavior.
    if (entry.is_directory())
      throw InputError(entry.path().string() + ": is a directory, expected a feature table");
    if (!entry.is_regular_file()) throw InputError(entry.path().string() + ": not a regular file");
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw InputError(features_dir.string() + ": no <behavior>_<modality>.csv files");

  std::map<std::string, std::vector<std::pair<std::string, extract::FeatureTable>>> by_behavior;
  for (const auto& file : files) {
    std::string behavior, modality;
    if (!SplitContextName(file.stem().string(), &behavior, &modality)) {
      throw InputError(file.string() + ": file name is not <behavior>_<modality>.csv");
    }
    by_behavior[behavior].emplace_back(modality, extract::ReadFeatureTable(file));
  }
  for (auto& [behavior, tables] : by_behavior) {
    BehaviorData data;
    data.behavior = behavior;
    std::set<std::pair<std::string, int>> keys;
    for (const auto& [modality, table] : tables) {
      for (std::size_t i = 0; i < table.num_rows(); ++i)
        keys.emplace(table.object[i], table.trial[i]);
    }
    std::map<std::pair<std::string, int>, std::size_t> index;
    for (const auto& key : keys) {
      index[key] = data.object.size();
      data.object.push_back(key.first);
      data.trial.push_back(key.second);
    }
    const std::size_t n = data.object.size();
    for (const auto& [modality, table] : tables) {
      data.modalities.push_back(modality);
      data.widths.push_back(table.num_features);
      std::vector<double> values(n * table.num_features, 0.0);
      std::vector<std::uint8_t> present(n, 0);
      for (std::size_t r = 0; r < table.num_rows(); ++r) {
        const std::size_t i = index[{table.object[r], table.trial[r]}];
        std::copy(table.row(r).begin(), table.row(r).end(),
                  values.begin() + i * table.num_features);
        present[i] = 1;
      }
      data.values.push_back(std::move(values));
      data.present.push_back(std::move(present));
    }
    for (const auto& attribute : dataset.attributes) {
      const auto& objects = label_table.by_attribute.at(attribute);
      std::vector<std::int8_t> labels(n, -1);
      for (std::size_t i = 0; i < n; ++i) {
        auto it = objects.find(data.object[i]);
        if (it != objects.end()) labels[i] = it->second ? 1 : 0;
      }
      data.labels.push_back(std::move(labels));
    }
    dataset.behaviors.push_back(std::move(data));
  }
  return dataset;
}

std::size_t AddInstance(BehaviorData* behavior, const std::string& object, int trial,
                        const std::vector<std::span<const double>>& rows,
                        const std::vector<std::int8_t>& labels) {
  if (rows.size() != behavior->modalities.size() || labels.size() != behavior->labels.size()) {
    throw std::invalid_argument("AddInstance: " + behavior->behavior + " expects " +
                                std::to_string(behavior->modalities.size()) + " modalities and " +
                                std::to_string(behavior->labels.size()) + " labels");
  }
  for (std::size_t m = 0; m < rows.size(); ++m) {
    if (!rows[m].empty() && rows[m].size() != behavior->widths[m]) {
      throw std::invalid_argument("AddInstance: " + behavior->context(m) + " expects " +
                                  std::to_string(behavior->widths[m]) + " values, got " +
                                  std::to_string(rows[m].size()));
    }
  }
  for (std::size_t m = 0; m < rows.size(); ++m) {
    if (rows[m].empty()) {
      behavior->values[m].insert(behavior->values[m].end(), behavior->widths[m], 0.0);
    } else {
      behavior->values[m].insert(behavior->values[m].end(), rows[m].begin(), rows[m].end());
    }
    behavior->present[m].push_back(rows[m].empty() ? 0 : 1);
  }
  for (std::size_t a = 0; a < labels.size(); ++a) behavior->labels[a].push_back(labels[a]);
  behavior->object.push_back(object);
  behavior->trial.push_back(trial);
  return behavior->num_instances() - 1;
}

}  // namespace onral::learn
