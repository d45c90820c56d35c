#include "learn/models.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"
#include "common/parallel.h"
#include "learn/observation_model.h"

namespace onral::learn {

bool FusedClassifier::Predict(const std::vector<std::span<const double>>& rows) const {
  double vote = 0, weight_sum = 0;
  int voters = 0, yes = 0;
  for (std::size_t m = 0; m < contexts.size() && m < rows.size(); ++m) {
    if (!contexts[m] || rows[m].empty()) continue;
    const bool p = contexts[m]->Predict(rows[m]);
    ++voters;
    yes += p;
    vote += weights[m] * (p ? 1.0 : -1.0);
    weight_sum += weights[m];
  }
  if (voters == 0) return majority;
  if (weight_sum == 0) vote = 2.0 * yes - voters;
  return vote > 0 ? true : (vote < 0 ? false : majority);
}

int ModelSet::BehaviorIndex(const std::string& behavior) const {
  auto it = std::find(behaviors.begin(), behaviors.end(), behavior);
  return it == behaviors.end() ? -1 : static_cast<int>(it - behaviors.begin());
}
int ModelSet::AttributeIndex(const std::string& attribute) const {
  auto it = std::find(attributes.begin(), attributes.end(), attribute);
  return it == attributes.end() ? -1 : static_cast<int>(it - attributes.begin());
}

ModelSet TrainModels(const Dataset& dataset, const std::vector<int>& attribute_indices,
                     const CrossValidationResult& cv, const LearnOptions& options) {
  ModelSet models;
  for (int a : attribute_indices) models.attributes.push_back(dataset.attributes[a]);
  std::map<std::pair<std::string, std::string>, double> kappa;  // (context, attribute)
  for (const auto& score : cv.contexts) kappa[{score.context, score.attribute}] = score.kappa;
  struct Job {
    std::size_t b, m, s;
  };
  std::vector<Job> jobs;
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    models.behaviors.push_back(data.behavior);
    models.modalities.push_back(data.modalities);
    models.fused.emplace_back(attribute_indices.size());
    for (std::size_t s = 0; s < attribute_indices.size(); ++s) {
      auto& fused = models.fused[b][s];
      fused.contexts.resize(data.modalities.size());
      fused.weights.assign(data.modalities.size(), 0.0);
      int positives = 0, total = 0;
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        const auto label = data.labels[attribute_indices[s]][i];
        if (label < 0) continue;
        ++total;
        positives += label == 1;
      }
      fused.majority = 2 * positives > total;
      for (std::size_t m = 0; m < data.modalities.size(); ++m) {
        auto it = kappa.find({data.context(m), models.attributes[s]});
        fused.weights[m] = it == kappa.end() ? 0.0 : std::max(0.0, it->second);
        jobs.push_back({b, m, s});
      }
    }
  }
  RunParallel(jobs.size(), options.num_threads, [&](std::size_t j) {
    const auto& job = jobs[j];
    const auto& data = dataset.behaviors[job.b];
    const int a = attribute_indices[job.s];
    std::vector<double> rows;
    std::vector<bool> labels;
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      if (data.labels[a][i] < 0 || !data.present[job.m][i]) continue;
      auto row = data.row(job.m, i);
      rows.insert(rows.end(), row.begin(), row.end());
      labels.push_back(data.labels[a][i] == 1);
    }
    if (labels.empty()) return;
    models.fused[job.b][job.s].contexts[job.m] =
        SvmClassifier::Train(rows, data.widths[job.m], labels, options.svm);
  });
  return models;
}

void SaveModels(const ModelSet& models, const std::filesystem::path& dir) {
  for (std::size_t s = 0; s < models.attributes.size(); ++s) {
    const auto attribute_dir = dir / models.attributes[s];
    std::ostringstream fusion;
    fusion << "behavior,modality,weight,majority\n";
    for (std::size_t b = 0; b < models.behaviors.size(); ++b) {
      const auto& fused = models.fused[b][s];
      for (std::size_t m = 0; m < fused.contexts.size(); ++m) {
        if (!fused.contexts[m]) continue;
        fused.contexts[m]->Save(attribute_dir /
                                (models.behaviors[b] + "_" + models.modalities[b][m] + ".svm"));
        fusion << models.behaviors[b] << ',' << models.modalities[b][m] << ','
               << FormatDouble(fused.weights[m]) << ',' << (fused.majority ? 1 : 0) << '\n';
      }
    }
    WriteFileAtomically(attribute_dir / "fusion.csv", fusion.str());
  }
}

namespace {

// A behavior or modality name as it appears in a file name (<behavior>_<modality>.svm).
bool IsPlainContextPart(const std::string& name, bool behavior) {
  if (name.empty() || name == "." || name == "..") return false;
  if (behavior && name.find('_') != std::string::npos) return false;
  return name.find_first_of("/\\,\"") == std::string::npos;
}

// Reads <attribute_dir>/fusion.csv into slot s of `models`.
void ReadFusion(const std::filesystem::path& attribute_dir, std::size_t s, ModelSet* models) {
  namespace fs = std::filesystem;
  const fs::path path = attribute_dir / "fusion.csv";
  std::error_code error;
  if (fs::is_directory(path, error))
    throw InputError(path.string() + ": is a directory, expected a file");
  if (!fs::exists(path, error)) {
    throw InputError(path.string() +
                     ": missing (every models/<attribute>/ folder has one; rerun onral-learn run)");
  }
  auto reader = CsvReader::FromFile(path);
  if (!reader.Next())
    throw InputError(path.string() +
                     ": empty file (expected header 'behavior,modality,weight,majority')");
  static const char* kHeader[] = {"behavior", "modality", "weight", "majority"};
  bool header_ok = reader.size() == 4;
  for (std::size_t k = 0; header_ok && k < 4; ++k) header_ok = Trim(reader.field(k)) == kHeader[k];
  if (!header_ok) reader.Fail("expected header 'behavior,modality,weight,majority'");
  const int header_line = reader.line();
  std::map<std::pair<std::string, std::string>, int> seen;  // context -> line
  std::map<std::string, std::pair<bool, int>> majority;     // behavior -> (majority, line)
  while (reader.Next()) {
    if (reader.size() != 4) {
      reader.Fail("expected 4 columns (behavior,modality,weight,majority), got " +
                  std::to_string(reader.size()));
    }
    const std::string behavior(Trim(reader.field(0))), modality(Trim(reader.field(1)));
    if (!IsPlainContextPart(behavior, true))
      reader.Fail("field behavior: '" + behavior + "' is not a behavior name");
    if (!IsPlainContextPart(modality, false))
      reader.Fail("field modality: '" + modality + "' is not a modality name");
    const auto [at, fresh] = seen.emplace(std::make_pair(behavior, modality), reader.line());
    if (!fresh)
      reader.Fail("context " + behavior + "_" + modality + " repeated (first at line " +
                  std::to_string(at->second) + ")");
    const double weight = reader.Number(2, "weight");
    if (!std::isfinite(weight) || weight < 0)
      reader.Fail("field weight (column 3): expected a finite number >= 0");
    const long majority_value = reader.Integer(3, "majority");
    if (majority_value != 0 && majority_value != 1)
      reader.Fail("field majority (column 4): expected 0 or 1");
    const auto [known, first] =
        majority.emplace(behavior, std::make_pair(majority_value == 1, reader.line()));
    if (!first && known->second.first != (majority_value == 1)) {
      reader.Fail("majority of behavior " + behavior + " differs from line " +
                  std::to_string(known->second.second));
    }
    int b = models->BehaviorIndex(behavior);
    if (b < 0) {
      b = static_cast<int>(models->behaviors.size());
      models->behaviors.push_back(behavior);
      models->modalities.emplace_back();
      models->fused.emplace_back(s + 1);
    }
    auto& modalities = models->modalities[b];
    auto it = std::find(modalities.begin(), modalities.end(), modality);
    std::size_t m = it - modalities.begin();
    if (it == modalities.end()) modalities.push_back(modality);
    for (auto& fused : models->fused[b]) {
      fused.contexts.resize(modalities.size());
      fused.weights.resize(modalities.size(), 0.0);
    }
    auto& fused = models->fused[b][s];
    fused.weights[m] = weight;
    fused.majority = majority_value == 1;
    fused.contexts[m] = SvmClassifier::Load(attribute_dir / (behavior + "_" + modality + ".svm"));
  }
  if (seen.empty()) {
    throw InputError(path.string() + ":" + std::to_string(header_line) +
                     ": a header and no rows (expected one row per trained context)");
  }
}

}  // namespace

ModelSet LoadModels(const std::filesystem::path& dir) {
  std::filesystem::path folder = dir.lexically_normal();
  if (folder.filename().empty()) folder = folder.parent_path();  // "models/"
  CheckLearnComplete(folder.parent_path(), "models/");
  return LoadModelsUnchecked(dir);
}

ModelSet LoadModelsUnchecked(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (!fs::is_directory(dir, error)) {
    throw InputError(dir.string() +
                     (fs::exists(dir, error) ? ": not a folder" : ": no such folder"));
  }
  // Every folder inside is an attribute: one without a fusion.csv is an error, never skipped.
  std::vector<fs::path> attribute_dirs;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_directory()) attribute_dirs.push_back(entry.path());
  }
  std::sort(attribute_dirs.begin(), attribute_dirs.end());
  if (attribute_dirs.empty()) throw InputError(dir.string() + ": no <attribute>/fusion.csv inside");
  ModelSet models;
  for (const auto& attribute_dir : attribute_dirs) {
    const std::size_t s = models.attributes.size();
    models.attributes.push_back(attribute_dir.filename().string());
    for (auto& per_behavior : models.fused) per_behavior.resize(s + 1);
    ReadFusion(attribute_dir, s, &models);
  }
  // Behaviors first seen in a later attribute: earlier slots get empty classifiers of the right
  // size.
  for (std::size_t b = 0; b < models.behaviors.size(); ++b) {
    for (auto& fused : models.fused[b]) {
      fused.contexts.resize(models.modalities[b].size());
      fused.weights.resize(models.modalities[b].size(), 0.0);
    }
  }
  return models;
}

}  // namespace onral::learn
