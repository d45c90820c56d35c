#pragma once
// A small recorded dataset for loop tests: 18 objects, 3 attributes, 5 behaviors with one
// modality each and 3 recorded trials per object; features carry the attributes plus noise.

#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "learn/dataset.h"

namespace onral::plan::testing {

inline learn::Dataset SmallRecordedDataset() {
  learn::Dataset d;
  d.attributes = {"heavy", "red", "soft"};
  // Which attribute each behavior senses, with its noise.
  const std::vector<std::string> behaviors = {"look", "grasp", "lift", "drop", "push"};
  const std::vector<int> senses = {1, 2, 0, 0, 2};
  const std::vector<double> noise = {0.2, 0.3, 0.25, 0.5, 0.3};
  for (const auto& b : behaviors) {
    learn::BehaviorData data;
    data.behavior = b;
    data.modalities = {"f"};
    data.widths = {3};
    data.values.resize(1);
    data.present.resize(1);
    data.labels.resize(3);
    d.behaviors.push_back(std::move(data));
  }
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (int o = 0; o < 18; ++o) {
    const std::string object = "obj" + std::to_string(10 + o);
    const std::vector<std::int8_t> labels = {static_cast<std::int8_t>(o % 2),
                                             static_cast<std::int8_t>((o / 2) % 2),
                                             static_cast<std::int8_t>((o * 7 / 3) % 2)};
    for (std::size_t b = 0; b < behaviors.size(); ++b) {
      for (int t = 1; t <= 3; ++t) {
        std::vector<double> row = {labels[senses[b]] + noise[b] * gauss(rng), gauss(rng),
                                   gauss(rng)};
        learn::AddInstance(&d.behaviors[b], object, t, {std::span<const double>(row)}, labels);
      }
    }
  }
  return d;
}

inline std::map<std::string, double> SmallCosts() {
  return {{"look", 0.5}, {"grasp", 4.5}, {"lift", 2.6}, {"drop", 2.6}, {"push", 4.5}};
}

}  // namespace onral::plan::testing
