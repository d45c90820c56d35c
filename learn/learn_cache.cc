#include "learn/learn_cache.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"
#include "common/version.h"

namespace onral::learn {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCacheFormat = "onral-learn-cache 1";

// Two FNV-1a 64 streams with different offsets: a 128-bit content hash (not cryptographic;
// it tells our own previous inputs from the current ones).
class Hasher {
 public:
  void Bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      a_ = (a_ ^ p[i]) * 0x100000001b3ULL;
      b_ = (b_ ^ p[i]) * 0x100000001b3ULL;
      b_ ^= b_ >> 29;
    }
  }
  void String(const std::string& s) {
    Number(static_cast<std::uint64_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  void Number(std::uint64_t v) { Bytes(&v, sizeof v); }
  void Double(double v) { Bytes(&v, sizeof v); }
  std::string Hex() const {
    char text[33];
    std::snprintf(text, sizeof text, "%016llx%016llx", static_cast<unsigned long long>(a_),
                  static_cast<unsigned long long>(b_));
    return text;
  }

 private:
  std::uint64_t a_ = 0xcbf29ce484222325ULL;
  std::uint64_t b_ = 0x84222325cbf29ce4ULL;
};

std::string FoldsKey(const std::map<std::string, int>& folds) {
  Hasher h;
  for (const auto& [object, fold] : folds) {
    h.String(object);
    h.Number(static_cast<std::uint64_t>(fold));
  }
  return h.Hex();
}

std::string ReadFirstLine(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) return {};
  return line;
}

// Scores of one behavior: "context,attribute,tp,fp,fn,tn,n,num_objects" (context empty:
// the behavior-level vote); kappa is recomputed from the counts.
std::string FormatScores(const std::string& key, const std::vector<Score>& contexts,
                         const std::vector<Score>& behaviors) {
  std::ostringstream out;
  out << "# key " << key << "\ncontext,attribute,tp,fp,fn,tn,n,num_objects\n";
  auto row = [&](const Score& s) {
    out << s.context << ',' << s.attribute << ',' << FormatDouble(s.confusion.tp) << ','
        << FormatDouble(s.confusion.fp) << ',' << FormatDouble(s.confusion.fn) << ','
        << FormatDouble(s.confusion.tn) << ',' << s.n << ',' << s.num_objects << '\n';
  };
  for (const auto& s : contexts) row(s);
  for (const auto& s : behaviors) row(s);
  return out.str();
}

// The cached scores of `behavior` if its file carries `key`.
bool ReadScores(const fs::path& path, const std::string& behavior, const std::string& key,
                std::vector<Score>* contexts, std::vector<Score>* behaviors) {
  std::error_code error;
  if (!fs::exists(path, error) || ReadFirstLine(path) != "# key " + key) return false;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // key
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream stream(line);
    for (std::string field; std::getline(stream, field, ',');) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.push_back("");
    if (fields.size() != 8) return false;  // damaged: recompute
    Score s;
    s.behavior = behavior;
    s.context = fields[0];
    s.attribute = fields[1];
    try {
      s.confusion = {std::stod(fields[2]), std::stod(fields[3]), std::stod(fields[4]),
                     std::stod(fields[5])};
      s.n = std::stoi(fields[6]);
      s.num_objects = std::stoi(fields[7]);
    } catch (const std::exception&) {
      return false;
    }
    s.kappa = s.confusion.Kappa();
    (s.context.empty() ? behaviors : contexts)->push_back(s);
  }
  return true;
}

std::set<std::pair<std::string, int>> ReadTrials(const fs::path& path, bool* found) {
  std::set<std::pair<std::string, int>> trials;
  std::error_code error;
  *found = fs::exists(path, error);
  if (!*found) return trials;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    const auto comma = line.rfind(',');
    if (comma == std::string::npos) continue;
    try {
      trials.emplace(line.substr(0, comma), std::stoi(line.substr(comma + 1)));
    } catch (const std::exception&) {
    }
  }
  return trials;
}

std::string FormatTrials(const BehaviorData& data) {
  std::ostringstream out;
  out << "object,trial\n";
  for (std::size_t i = 0; i < data.num_instances(); ++i)
    out << data.object[i] << ',' << data.trial[i] << '\n';
  return out.str();
}

// The behaviors `names` of `dataset`, in its order.
Dataset Subset(const Dataset& dataset, const std::set<std::string>& names) {
  Dataset subset;
  subset.attributes = dataset.attributes;
  for (const auto& data : dataset.behaviors) {
    if (names.count(data.behavior)) subset.behaviors.push_back(data);
  }
  return subset;
}

}  // namespace

std::string BehaviorKey(const Dataset& dataset, std::size_t b,
                        const std::vector<int>& attribute_indices,
                        const std::map<std::string, int>& folds, const LearnOptions& options) {
  const BehaviorData& data = dataset.behaviors[b];
  Hasher h;
  h.String(kCacheFormat);
  h.String(CodeVersion());
  // Options.
  h.Number(static_cast<std::uint64_t>(options.svm.kernel));
  h.Double(options.svm.c);
  h.Double(options.svm.gamma);
  h.Number(options.svm.balance_classes);
  h.Double(options.svm.tolerance);
  h.Number(static_cast<std::uint64_t>(options.folds.num_folds));
  h.Number(options.folds.seed);
  h.Number(options.nested_fusion_weights);
  h.String(FoldsKey(folds));
  // The instances and their features.
  h.String(data.behavior);
  h.Number(data.modalities.size());
  for (std::size_t m = 0; m < data.modalities.size(); ++m) {
    h.String(data.modalities[m]);
    h.Number(data.widths[m]);
  }
  h.Number(data.num_instances());
  for (std::size_t i = 0; i < data.num_instances(); ++i) {
    h.String(data.object[i]);
    h.Number(static_cast<std::uint64_t>(data.trial[i]));
  }
  for (std::size_t m = 0; m < data.modalities.size(); ++m) {
    h.Bytes(data.present[m].data(), data.present[m].size());
    h.Bytes(data.values[m].data(), data.values[m].size() * sizeof(double));
  }
  // The scored attributes and their labels.
  for (int a : attribute_indices) {
    h.String(dataset.attributes[a]);
    h.Bytes(data.labels[a].data(), data.labels[a].size());
  }
  return h.Hex();
}

CachedCrossValidation CrossValidateCached(const Dataset& dataset,
                                          const std::vector<int>& attribute_indices,
                                          const LearnOptions& options, const fs::path& cache_dir,
                                          const ProgressCallback& progress) {
  CachedCrossValidation result;
  const auto folds = SharedFolds(dataset, attribute_indices, options.folds);
  const std::string folds_key = FoldsKey(folds);
  const std::string old_folds_key = ReadFirstLine(cache_dir / "folds.key");
  result.folds_changed = !old_folds_key.empty() && old_folds_key != folds_key;
  result.folds = old_folds_key.empty()  ? FoldsComparison::kFirstRun
                 : result.folds_changed ? FoldsComparison::kChanged
                                        : FoldsComparison::kUnchanged;

  struct Cached {
    std::vector<Score> contexts, behaviors;
    bool hit = false;
  };
  std::vector<Cached> cached(dataset.behaviors.size());
  std::set<std::string> to_compute;
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    const std::string key = BehaviorKey(dataset, b, attribute_indices, folds, options);
    result.keys[data.behavior] = key;
    BehaviorChange change;
    change.behavior = data.behavior;
    bool known = false;
    const auto old_trials = ReadTrials(cache_dir / (data.behavior + ".trials.csv"), &known);
    change.had_cache = known;
    std::set<std::pair<std::string, int>> now;
    for (std::size_t i = 0; i < data.num_instances(); ++i)
      now.emplace(data.object[i], data.trial[i]);
    if (known) {
      std::set_difference(now.begin(), now.end(), old_trials.begin(), old_trials.end(),
                          std::back_inserter(change.new_trials));
      std::set_difference(old_trials.begin(), old_trials.end(), now.begin(), now.end(),
                          std::back_inserter(change.removed_trials));
    }
    cached[b].hit = ReadScores(cache_dir / (data.behavior + ".cv.csv"), data.behavior, key,
                               &cached[b].contexts, &cached[b].behaviors);
    // The cached rows must be exactly this behavior's (contexts x attributes, attributes).
    if (cached[b].hit &&
        (cached[b].contexts.size() != data.modalities.size() * attribute_indices.size() ||
         cached[b].behaviors.size() != attribute_indices.size())) {
      cached[b].hit = false;
    }
    change.recomputed = !cached[b].hit;
    if (change.recomputed) to_compute.insert(data.behavior);
    result.changes.push_back(std::move(change));
  }

  CrossValidationResult computed;
  if (!to_compute.empty()) {
    // The full run's deal, so the recomputed behaviors score exactly as in a full run.
    computed = CrossValidateWithFolds(Subset(dataset, to_compute), attribute_indices, folds,
                                      options, progress);
  }

  // Merge in dataset order (CrossValidate's order: per behavior, contexts then the votes).
  std::map<std::string, std::pair<std::vector<Score>, std::vector<Score>>> fresh;
  for (const auto& s : computed.contexts) fresh[s.behavior].first.push_back(s);
  for (const auto& s : computed.behaviors) fresh[s.behavior].second.push_back(s);
  std::vector<Score> behavior_scores;
  std::error_code error;
  fs::create_directories(cache_dir, error);
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    const std::vector<Score>* contexts = &cached[b].contexts;
    const std::vector<Score>* behaviors = &cached[b].behaviors;
    if (!cached[b].hit) {
      contexts = &fresh[data.behavior].first;
      behaviors = &fresh[data.behavior].second;
      const std::string& key = result.keys[data.behavior];
      WriteFileAtomically(cache_dir / (data.behavior + ".cv.csv"),
                          FormatScores(key, *contexts, *behaviors));
      WriteFileAtomically(cache_dir / (data.behavior + ".trials.csv"), FormatTrials(data));
      WriteFileAtomically(cache_dir / (data.behavior + ".key"), key + "\n");
    } else if (!result.changes[b].new_trials.empty() || !result.changes[b].removed_trials.empty()) {
      WriteFileAtomically(cache_dir / (data.behavior + ".trials.csv"), FormatTrials(data));
    }
    result.cv.contexts.insert(result.cv.contexts.end(), contexts->begin(), contexts->end());
    result.cv.behaviors.insert(result.cv.behaviors.end(), behaviors->begin(), behaviors->end());
  }
  WriteFileAtomically(cache_dir / "folds.key", folds_key + "\n");
  return result;
}

ModelSet TrainModelsCached(const Dataset& dataset, const std::vector<int>& attribute_indices,
                           const CachedCrossValidation& cv, const LearnOptions& options,
                           const fs::path& models_dir, const fs::path& cache_dir,
                           ModelReuse* reuse) {
  // Which (attribute, behavior) models on disk were trained under which key.
  std::map<std::pair<std::string, std::string>, std::string> recorded;
  {
    std::ifstream in(cache_dir / "models.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::vector<std::string> fields;
      std::stringstream stream(line);
      for (std::string field; std::getline(stream, field, ',');) fields.push_back(field);
      if (fields.size() == 3) recorded[{fields[0], fields[1]}] = fields[2];
    }
  }
  std::vector<std::string> attributes;
  for (int a : attribute_indices) attributes.push_back(dataset.attributes[a]);
  std::set<std::string> reusable;
  for (const auto& data : dataset.behaviors) {
    const auto key = cv.keys.find(data.behavior);
    bool all = key != cv.keys.end();
    for (const auto& attribute : attributes) {
      if (!all) break;
      auto it = recorded.find({attribute, data.behavior});
      all = it != recorded.end() && it->second == key->second;
    }
    if (all) reusable.insert(data.behavior);
  }
  ModelSet old;
  if (!reusable.empty()) {
    try {
      old = LoadModelsUnchecked(models_dir);
    } catch (const std::exception&) {
      reusable.clear();  // unreadable: train everything
    }
  }
  std::set<std::string> to_train;
  for (const auto& data : dataset.behaviors) {
    if (!reusable.count(data.behavior)) to_train.insert(data.behavior);
  }
  ModelSet trained = TrainModels(Subset(dataset, to_train), attribute_indices, cv.cv, options);

  ModelSet models;
  models.attributes = attributes;
  for (const auto& data : dataset.behaviors) {
    models.behaviors.push_back(data.behavior);
    models.modalities.push_back(data.modalities);
    std::vector<FusedClassifier> fused(attributes.size());
    const int tb = trained.BehaviorIndex(data.behavior);
    const int ob = old.BehaviorIndex(data.behavior);
    for (std::size_t s = 0; s < attributes.size(); ++s) {
      if (tb >= 0) {
        fused[s] = std::move(trained.fused[tb][s]);
        continue;
      }
      // Reuse: the old set's modalities may be a subset in another order (contexts never
      // trained are absent from fusion.csv); map them by name. Weights and majority come
      // from the unchanged inputs, so they are the old ones.
      FusedClassifier& f = fused[s];
      f.contexts.resize(data.modalities.size());
      f.weights.assign(data.modalities.size(), 0.0);
      const int os = old.AttributeIndex(attributes[s]);
      if (ob < 0 || os < 0) continue;
      FusedClassifier& from = old.fused[ob][os];
      f.majority = from.majority;
      for (std::size_t m = 0; m < data.modalities.size(); ++m) {
        const auto& names = old.modalities[ob];
        const auto it = std::find(names.begin(), names.end(), data.modalities[m]);
        if (it == names.end()) continue;
        const std::size_t om = it - names.begin();
        if (om < from.contexts.size()) f.contexts[m] = std::move(from.contexts[om]);
        if (om < from.weights.size()) f.weights[m] = from.weights[om];
      }
    }
    models.fused.push_back(std::move(fused));
    if (reuse) (tb >= 0 ? reuse->trained : reuse->reused).push_back(data.behavior);
  }
  return models;
}

void RecordModels(const ModelSet& models, const std::map<std::string, std::string>& keys,
                  const fs::path& cache_dir) {
  std::ostringstream out;
  out << "attribute,behavior,key\n";
  for (const auto& attribute : models.attributes) {
    for (const auto& behavior : models.behaviors) {
      auto it = keys.find(behavior);
      if (it != keys.end()) out << attribute << ',' << behavior << ',' << it->second << '\n';
    }
  }
  WriteFileAtomically(cache_dir / "models.csv", out.str());
}

std::string FormatLearnChanges(const CachedCrossValidation& cv, const ModelReuse* models) {
  std::ostringstream out;
  std::vector<std::string> recomputed, reused;
  for (const auto& c : cv.changes) (c.recomputed ? recomputed : reused).push_back(c.behavior);
  auto join = [](const std::vector<std::string>& items) {
    std::string text;
    for (const auto& item : items) text += (text.empty() ? "" : " ") + item;
    return text.empty() ? std::string("(none)") : text;
  };
  out << "# onral-learn: what this run recomputed (per-behavior cache in learn_cache/)\n";
  switch (cv.folds) {
    case FoldsComparison::kFirstRun:
      out << "folds: first run (no earlier fold assignment in learn_cache/)\n";
      break;
    case FoldsComparison::kUnchanged:
      out << "folds: unchanged since the last run\n";
      break;
    case FoldsComparison::kChanged:
      out << "folds: changed (new or relabeled objects: every behavior recomputed)\n";
      break;
    case FoldsComparison::kNotCompared:
      out << "folds: not compared (no cache used: every behavior recomputed)\n";
      break;
  }
  out << "cross-validation recomputed: " << join(recomputed) << '\n';
  out << "cross-validation reused: " << join(reused) << '\n';
  if (models) {
    out << "models trained: " << join(models->trained) << '\n';
    out << "models reused: " << join(models->reused) << '\n';
  }
  std::vector<std::string> first_time;
  for (const auto& c : cv.changes)
    if (!c.had_cache) first_time.push_back(c.behavior);
  if (!first_time.empty()) out << "not in the cache before: " << join(first_time) << '\n';
  for (const auto& c : cv.changes) {
    if (!c.had_cache) continue;
    if (c.new_trials.empty() && c.removed_trials.empty()) continue;
    out << c.behavior << ": " << c.new_trials.size() << " new trial"
        << (c.new_trials.size() == 1 ? "" : "s");
    for (std::size_t i = 0; i < c.new_trials.size() && i < 8; ++i) {
      out << (i == 0 ? " (" : ", ") << c.new_trials[i].first << " trial_" << c.new_trials[i].second;
    }
    if (!c.new_trials.empty()) out << (c.new_trials.size() > 8 ? ", ...)" : ")");
    if (!c.removed_trials.empty()) out << ", " << c.removed_trials.size() << " removed";
    out << '\n';
  }
  return out.str();
}

}  // namespace onral::learn
