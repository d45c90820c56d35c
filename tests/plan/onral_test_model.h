#pragma once

#include <string>
#include <vector>

#include "learn/observation_model.h"

// A Theta with the same diagonal d for every (attribute, behavior) and n_labeled counts.
inline onral::learn::ObservationModel UniformTheta(const std::vector<std::string>& attributes,
                                                   const std::vector<std::string>& behaviors,
                                                   double d, int n_labeled = 0) {
  onral::learn::ObservationModel theta;
  for (const auto& a : attributes) {
    for (const auto& b : behaviors) {
      onral::learn::ObservationModelEntry e;
      e.attribute = a;
      e.behavior = b;
      e.tp = e.tn = 10 * d;
      e.fp = e.fn = 10 * (1 - d);
      e.n_labeled = n_labeled;
      theta.entries.push_back(e);
    }
  }
  return theta;
}
