#include "plan/experiment/recorded_trials.h"

#include "common/check.h"

namespace onral::plan {

TrialLibrary BuildTrialLibrary(const learn::Dataset& recorded) {
  TrialLibrary library;
  library.recorded = &recorded;
  library.instances.resize(recorded.behaviors.size());
  const std::size_t num_attributes = recorded.attributes.size();
  for (std::size_t b = 0; b < recorded.behaviors.size(); ++b) {
    const auto& data = recorded.behaviors[b];
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      library.instances[b][data.object[i]].push_back(i);
      auto& truth = library.truth[data.object[i]];
      if (truth.empty()) truth.assign(num_attributes, -1);
      for (std::size_t a = 0; a < num_attributes; ++a) {
        if (truth[a] < 0 && data.labels[a][i] >= 0) truth[a] = data.labels[a][i];
      }
    }
  }
  return library;
}

DrawnTrial DrawTrial(const TrialLibrary& library, std::size_t b, const std::string& object,
                     std::mt19937_64* rng) {
  ONRAL_CHECK(b < library.instances.size());
  DrawnTrial drawn;
  auto it = library.instances[b].find(object);
  if (it == library.instances[b].end() || it->second.empty()) return drawn;
  std::uniform_int_distribution<std::size_t> pick(0, it->second.size() - 1);
  const std::size_t i = it->second[pick(*rng)];
  const auto& data = library.recorded->behaviors[b];
  drawn.instance = static_cast<long>(i);
  drawn.rows.resize(data.modalities.size());
  for (std::size_t m = 0; m < data.modalities.size(); ++m) {
    if (data.present[m][i]) drawn.rows[m] = data.row(m, i);
  }
  return drawn;
}

int ObserveTrial(const std::vector<const learn::FusedClassifier*>& classifiers,
                 const DrawnTrial& trial) {
  int z = 0;
  for (std::size_t i = 0; i < classifiers.size(); ++i) {
    ONRAL_CHECK(classifiers[i] != nullptr);
    if (classifiers[i]->Predict(trial.rows)) z |= 1 << i;
  }
  return z;
}

PredictionCache::PredictionCache(std::size_t num_slots,
                                 const std::vector<std::size_t>& num_instances)
    : num_instances_(num_instances), values_(num_slots) {
  for (auto& per_behavior : values_) {
    for (std::size_t count : num_instances_)
      per_behavior.push_back(std::make_unique<std::atomic<std::int8_t>[]>(count));
  }
  for (std::size_t slot = 0; slot < num_slots; ++slot) Clear(slot);
}

void PredictionCache::Clear(std::size_t slot) {
  ONRAL_CHECK(slot < values_.size());
  for (std::size_t b = 0; b < num_instances_.size(); ++b) {
    for (std::size_t i = 0; i < num_instances_[b]; ++i)
      values_[slot][b][i].store(kUnknown, std::memory_order_relaxed);
  }
}

bool PredictionCache::Predict(std::size_t slot, std::size_t b, const DrawnTrial& trial,
                              const learn::FusedClassifier& classifier) const {
  ONRAL_CHECK(slot < values_.size() && b < num_instances_.size() && trial.instance >= 0 &&
              static_cast<std::size_t>(trial.instance) < num_instances_[b]);
  std::atomic<std::int8_t>& value = values_[slot][b][trial.instance];
  std::int8_t known = value.load(std::memory_order_relaxed);
  if (known == kUnknown) {
    known = classifier.Predict(trial.rows) ? 1 : 0;
    value.store(known, std::memory_order_relaxed);
  }
  return known == 1;
}

std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  auto mix = [](std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  };
  return mix(mix(mix(seed) ^ stream) ^ index);
}

}  // namespace onral::plan
