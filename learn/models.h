#pragma once

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/svm_classifier.h"

namespace onral::learn {

/// A behavior's classifier of one attribute: one SVM per context, fused by a vote weighted
/// with each context's cross-validated kappa (negative kappa: no vote).
struct FusedClassifier {
  std::vector<std::optional<SvmClassifier>> contexts;  // per modality; empty if never trained
  std::vector<double> weights;                         // per modality
  bool majority = false;                               // tie-breaker: majority training class

  /// `rows[m]` are the modality-m features of one trial (empty span: absent).
  bool Predict(const std::vector<std::span<const double>>& rows) const;
};

/// Final models of the selected attributes, trained on every labeled instance.
struct ModelSet {
  std::vector<std::string> attributes;
  std::vector<std::string> behaviors;
  std::vector<std::vector<std::string>> modalities;  // [b]
  std::vector<std::vector<FusedClassifier>> fused;   // [b][attribute slot]

  int BehaviorIndex(const std::string& behavior) const;
  int AttributeIndex(const std::string& attribute) const;
};

/// Trains every context of every behavior on all labeled instances of each attribute in
/// `attribute_indices`; fusion weights are the contexts' kappas in `cv` (same attributes).
ModelSet TrainModels(const Dataset& dataset, const std::vector<int>& attribute_indices,
                     const CrossValidationResult& cv, const LearnOptions& options);

/// Writes models/<attribute>/<behavior>_<modality>.svm (+ .scale) and
/// models/<attribute>/fusion.csv (behavior,modality,weight,majority), each atomically.
void SaveModels(const ModelSet& models, const std::filesystem::path& dir);
/// Reads a models/ folder checked as a whole (every attribute folder, fusion.csv row and model
/// file). In a learn folder (see CheckLearnComplete()) its last run must have finished and
/// written models/. @throws onral::InputError naming the file.
ModelSet LoadModels(const std::filesystem::path& dir);
/// LoadModels() without the completion check: for onral-learn run itself, which reuses the
/// previous run's models while its own run is unfinished.
ModelSet LoadModelsUnchecked(const std::filesystem::path& dir);

}  // namespace onral::learn
