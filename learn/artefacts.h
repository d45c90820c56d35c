#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/observation_model.h"

namespace onral::learn {

/// Options of BuildObservationModel().
struct ObservationModelOptions {
  /// A behavior whose cross-validated kappa is <= 0 is no better than chance: its counts are
  /// replaced by those expected from independent truth and prediction (same marginals), so
  /// Theta carries no evidence instead of the reverse evidence that held-out CV on few
  /// objects produces for uninformative features (a held-out object shifts the training
  /// class balance against itself).
  bool chance_floor = true;
};

/// Theta of the selected attributes: behavior-level CV counts add-one smoothed, raw kappa,
/// and the number of labeled instances of the attribute in the behavior (IE's count).
ObservationModel BuildObservationModel(const Dataset& dataset, const CrossValidationResult& cv,
                                       const std::vector<std::string>& attributes,
                                       const ObservationModelOptions& options = {});

/// Writes <dir>/<behavior>_<modality>.csv (attribute,tp,fp,fn,tn,kappa,n) for every context
/// and <dir>/behaviors.csv (behavior,attribute,tp,fp,fn,tn,kappa,n) for the fused votes.
void WriteCrossValidation(const std::filesystem::path& dir, const CrossValidationResult& cv);

/// One attribute a line.
void WriteAttributes(const std::filesystem::path& path, const std::vector<std::string>& attributes);
/// @throws onral::InputError naming the file (empty file, blank names).
std::vector<std::string> ReadAttributes(const std::filesystem::path& path);

}  // namespace onral::learn
