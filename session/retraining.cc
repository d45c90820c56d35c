#include "session/retraining.h"

#include <nlohmann/json.hpp>
#include <system_error>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/json_strict.h"
#include "learn/artefacts.h"
#include "learn/models.h"

namespace onral::session {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A kept attribute's model files: linked, not copied (a generation's files are never rewritten).
void LinkFolder(const fs::path& from, const fs::path& to) {
  std::error_code error;
  if (!fs::is_directory(from, error))
    throw InputError(from.string() + ": no such folder (the previous generation's models)");
  fs::create_directories(to);
  for (const auto& entry : fs::directory_iterator(from)) {
    if (!entry.is_regular_file()) continue;
    const fs::path target = to / entry.path().filename();
    fs::create_hard_link(entry.path(), target, error);
    if (error) fs::copy_file(entry.path(), target, fs::copy_options::overwrite_existing);
  }
}

}  // namespace

std::vector<learn::Score> ReadScores(const fs::path& path) {
  const json j = ParseJsonStrictly(ReadFile(path), path.string());
  std::vector<learn::Score> scores;
  try {
    for (const auto& s : j.at("behaviors")) {
      learn::Score score;
      score.behavior = s.at("behavior").get<std::string>();
      score.attribute = s.at("attribute").get<std::string>();
      score.confusion = {s.at("tp").get<double>(), s.at("fp").get<double>(),
                         s.at("fn").get<double>(), s.at("tn").get<double>()};
      score.kappa = s.at("kappa").get<double>();
      score.n = JsonInt(s.at("n"), "n");
      score.num_objects = JsonInt(s.at("num_objects"), "num_objects");
      scores.push_back(std::move(score));
    }
  } catch (const std::exception& e) {  // nlohmann's, or JsonInt()'s
    throw InputError(path.string() + ": " + e.what());
  }
  return scores;
}

GenerationUpdate WriteGeneration(const learn::Dataset& dataset,
                                 const std::vector<std::string>& attributes,
                                 const std::vector<int>& attribute_indices,
                                 const std::set<int>& changed, const learn::LearnOptions& options,
                                 const fs::path& previous, const fs::path& next) {
  GenerationUpdate update;
  std::vector<int> indices;
  for (int slot : changed) indices.push_back(attribute_indices[slot]);
  std::vector<learn::Score> retrained_scores;
  if (!indices.empty()) {
    // As the loop: one cross-validation (one shared fold deal) over the changed attributes.
    const learn::CrossValidationResult cv = learn::CrossValidate(dataset, indices, options);
    learn::SaveModels(learn::TrainModels(dataset, indices, cv, options), next / "models");
    retrained_scores = cv.behaviors;
  }
  const std::vector<learn::Score> kept_scores = changed.size() < attributes.size()
                                                    ? ReadScores(previous / "scores.json")
                                                    : std::vector<learn::Score>{};
  // In slot order, as the loop merges its per-attribute scores.
  std::vector<learn::Score> scores;
  for (std::size_t slot = 0; slot < attributes.size(); ++slot) {
    const bool retrained = changed.count(static_cast<int>(slot)) > 0;
    (retrained ? update.retrained : update.kept).push_back(attributes[slot]);
    if (!retrained) {
      LinkFolder(previous / "models" / attributes[slot], next / "models" / attributes[slot]);
    }
    for (const auto& s : retrained ? retrained_scores : kept_scores) {
      if (s.attribute == attributes[slot]) scores.push_back(s);
    }
  }
  json out = json::array();
  for (const auto& s : scores) {
    out.push_back({{"attribute", s.attribute},
                   {"behavior", s.behavior},
                   {"tp", s.confusion.tp},
                   {"fp", s.confusion.fp},
                   {"fn", s.confusion.fn},
                   {"tn", s.confusion.tn},
                   {"kappa", s.kappa},
                   {"n", s.n},
                   {"num_objects", s.num_objects}});
  }
  WriteFileAtomically(next / "scores.json", json{{"behaviors", out}}.dump(1) + "\n");
  learn::CrossValidationResult merged;
  merged.behaviors = std::move(scores);
  update.theta = learn::BuildObservationModel(dataset, merged, attributes);
  learn::WriteObservationModel(next / "observation_model.csv", update.theta);
  return update;
}

}  // namespace onral::session
