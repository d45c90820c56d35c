#include "session/live_dataset.h"

#include <algorithm>
#include <cstdint>
#include <span>
#include <system_error>

#include "common/csv.h"
#include "common/json_strict.h"
#include "learn/artefacts.h"
#include "learn/observation_model.h"
#include "plan/onral_model.h"

namespace onral::session {
namespace fs = std::filesystem;

LiveDataset::LiveDataset(const fs::path& dir, const std::map<std::string, double>& costs) {
  std::error_code error;
  if (!fs::is_directory(dir, error))
    throw InputError("--dataset-dir " + dir.string() + ": no such folder");
  for (const char* name : {"attributes.txt", "observation_model.csv", "labels.csv"}) {
    if (!fs::is_regular_file(dir / name, error))
      throw InputError((dir / name).string() + ": no such file (run onral-learn run first)");
  }
  learn::CheckLearnComplete(dir, "models/");
  dataset_ = learn::LoadDataset(dir / "features", dir / "labels.csv");
  attributes_ = learn::ReadAttributes(dir / "attributes.txt");
  for (const auto& a : attributes_) {
    const int index = dataset_.AttributeIndex(a);
    if (index < 0)
      throw InputError((dir / "attributes.txt").string() + ": attribute '" + a + "' has no labels");
    attribute_indices_.push_back(index);
  }
  for (std::size_t b = 0; b < dataset_.behaviors.size(); ++b) {
    const std::string& name = dataset_.behaviors[b].behavior;
    const std::string role = plan::BehaviorRole(name);
    if (!plan::IsKnownRole(role)) continue;
    if (!costs.count(name) && !costs.count(role)) {
      throw InputError("costs: no cost for behavior '" + name + "'");
    }
    behaviors_.push_back(name);
    recorded_behavior_.push_back(b);
  }
  if (behaviors_.empty()) throw InputError(dir.string() + ": no behavior with a known role");
  for (std::size_t b = 0; b < dataset_.behaviors.size(); ++b) {
    const auto& data = dataset_.behaviors[b];
    for (std::size_t i = 0; i < data.num_instances(); ++i)
      instance_of_[{b, data.object[i], data.trial[i]}] = i;
  }
}

void LiveDataset::Apply(const nlohmann::json& record, const fs::path& journal) {
  const std::string behavior = record.at("behavior").get<std::string>();
  const std::string object = record.at("object").get<std::string>();
  const int trial = JsonInt(record.at("trial"), "trial");
  const int b = dataset_.BehaviorIndex(behavior);
  if (b < 0)
    throw InputError(journal.string() + ": behavior '" + behavior + "' is not in the dataset");
  auto& data = dataset_.behaviors[b];
  std::vector<std::int8_t> labels(dataset_.attributes.size(), -1);
  for (const auto& [name, value] : record.at("labels").items()) {
    const int a = dataset_.AttributeIndex(name);
    if (a < 0)
      throw InputError(journal.string() + ": attribute '" + name + "' is not in the dataset");
    labels[a] = static_cast<std::int8_t>(JsonInteger(value, "labels", -1, 1));
  }
  const auto key = std::make_tuple(static_cast<std::size_t>(b), object, trial);
  const auto it = instance_of_.find(key);
  if (it != instance_of_.end()) {
    for (std::size_t a = 0; a < labels.size(); ++a) {
      if (labels[a] >= 0) data.labels[a][it->second] = labels[a];
    }
    return;
  }
  const auto rows = record.at("rows").get<std::vector<std::vector<double>>>();
  std::vector<std::span<const double>> spans;
  for (const auto& row : rows) spans.emplace_back(row.data(), row.size());
  instance_of_[key] = learn::AddInstance(&data, object, trial, spans, labels);
}

double LiveDataset::AutoDelta() const {
  std::size_t most = 0;
  for (std::size_t b : recorded_behavior_)
    most = std::max(most, dataset_.behaviors[b].num_instances());
  return static_cast<double>(most + 1);
}

}  // namespace onral::session
