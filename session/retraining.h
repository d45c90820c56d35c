#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/observation_model.h"

namespace onral::session {

/// What WriteGeneration() did.
struct GenerationUpdate {
  std::vector<std::string> retrained;  // attributes cross-validated and trained anew
  std::vector<std::string>
      kept;  // attributes whose models and scores came from the previous generation
  learn::ObservationModel theta;  // the new generation's Theta (also in its observation_model.csv)
};

/// The loop's retraining (RunOnralLoop after pretraining and after each batch), as files: the
/// attributes `changed` (slots of `attributes`, whose dataset indices are `attribute_indices`)
/// are cross-validated and trained on `dataset` with `options`, in memory and only they; the
/// others keep the models and behavior-level scores of generation folder `previous`; Theta is
/// rebuilt from all scores. Writes `next`/models/<attribute>/ (kept ones as hard links),
/// `next`/scores.json and `next`/observation_model.csv. `previous` may be empty only when
/// every attribute is in `changed`. @throws InputError naming a file of `previous` that is
/// missing or malformed.
GenerationUpdate WriteGeneration(const learn::Dataset& dataset,
                                 const std::vector<std::string>& attributes,
                                 const std::vector<int>& attribute_indices,
                                 const std::set<int>& changed, const learn::LearnOptions& options,
                                 const std::filesystem::path& previous,
                                 const std::filesystem::path& next);

/// The behavior-level scores a generation folder's scores.json holds. @throws InputError.
std::vector<learn::Score> ReadScores(const std::filesystem::path& path);

}  // namespace onral::session
