#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/observation_model.h"

namespace onral::learn {

/// Theta of the selected attributes: behavior-level CV counts add-one smoothed, raw kappa,
/// and the number of labeled instances of the attribute in the behavior (IE's count).
ObservationModel BuildObservationModel(const Dataset& dataset, const CrossValidationResult& cv,
                                       const std::vector<std::string>& attributes);

/// Writes <dir>/<behavior>_<modality>.csv (attribute,tp,fp,fn,tn,kappa,n) for every context
/// and <dir>/behaviors.csv (behavior,attribute,tp,fp,fn,tn,kappa,n) for the fused votes.
void WriteCrossValidation(const std::filesystem::path& dir, const CrossValidationResult& cv);

/// One attribute a line.
void WriteAttributes(const std::filesystem::path& path, const std::vector<std::string>& attributes);
/// @throws onral::InputError naming the file (empty file, blank names).
std::vector<std::string> ReadAttributes(const std::filesystem::path& path);

}  // namespace onral::learn
