#pragma once

#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"

namespace onral::learn {

/// Options of the attribute selection of the experiment protocol (paper Sec. IV).
struct SelectionOptions {
  int num_attributes = 10;       // |P|
  int min_positive_objects = 5;  // an attribute needs this many objects with it ...
  int min_negative_objects = 5;  // ... and this many without it
};

/// How many objects are labeled with and without an attribute (in any behavior).
struct LabeledObjectCounts {
  std::string attribute;
  int positive = 0;
  int negative = 0;
};

/// The counts of every attribute of the dataset, in dataset order.
std::vector<LabeledObjectCounts> CountLabeledObjects(const Dataset& dataset);

/// Attributes with enough positive and negative labeled objects (their dataset indices, in
/// dataset order): the candidates CrossValidate() scores before selection.
std::vector<int> CandidateAttributes(const Dataset& dataset, const SelectionOptions& options);

/// Why CandidateAttributes() found none, for the user: the thresholds and their flags, the
/// attributes closest to them with their counts, and the largest --min-positive and
/// --min-negative that keep an attribute.
std::string NoCandidateMessage(const Dataset& dataset, const SelectionOptions& options);

/// The `num_attributes` most learnable candidates: ranked by the best behavior-level (fused)
/// kappa, the quality the planner sees, then by the best context kappa, then by name.
std::vector<std::string> SelectAttributes(const CrossValidationResult& cv,
                                          const SelectionOptions& options);

}  // namespace onral::learn
