#pragma once

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include "learn/dataset.h"
#include "tests/testing/scratch.h"

namespace onral::learn::testing {

inline std::filesystem::path Scratch(const std::string& name) {
  return onral::testing::ScratchDir(name);
}

/// One behavior "look" with one modality of `width` features; `num_objects` objects with
/// `trials` trials each; attribute 0 "a" labeled by `label(object)`; features by `feature`.
template <typename Label, typename Feature>
Dataset MakeDataset(int num_objects, int trials, std::size_t width, Label label, Feature feature) {
  Dataset dataset;
  dataset.attributes = {"a"};
  BehaviorData data;
  data.behavior = "look";
  data.modalities = {"color"};
  data.widths = {width};
  data.values.resize(1);
  data.present.resize(1);
  data.labels.resize(1);
  for (int o = 0; o < num_objects; ++o) {
    for (int t = 1; t <= trials; ++t) {
      data.object.push_back("object" + std::to_string(o));
      data.trial.push_back(t);
      for (std::size_t j = 0; j < width; ++j) data.values[0].push_back(feature(o, t, j));
      data.present[0].push_back(1);
      data.labels[0].push_back(label(o) ? 1 : 0);
    }
  }
  dataset.behaviors.push_back(std::move(data));
  return dataset;
}

}  // namespace onral::learn::testing
