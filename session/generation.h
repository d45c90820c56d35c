#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "learn/models.h"
#include "learn/observation_model.h"
#include "plan/alpha_vectors.h"
#include "plan/experiment/loop.h"
#include "plan/pomdp.h"

namespace onral::session {

/// A query's POMDP, built from a generation's Theta as the loop builds it, and its policy
/// (empty for the random strategies, which plan without one).
struct QueryPolicy {
  std::unique_ptr<plan::Pomdp> pomdp;
  plan::AlphaVectors policy;
};

/// The file of a generation folder holding the Theta the planner uses when it differs from
/// observation_model.csv (kItrsCalibrated's tempered one).
inline constexpr const char kPlanningModelFile[] = "planning_model.csv";

/// One generation of a session's state loaded (gen_<g>/: the models and Theta retraining
/// wrote), with the policies solved on it, one per set of queried attributes.
class Generation {
 public:
  Generation() = default;
  Generation(const Generation&) = delete;  // the classifiers point into the models
  Generation& operator=(const Generation&) = delete;

  /// Loads `dir`'s models/ and Theta (its planning_model.csv if there, else its
  /// observation_model.csv) for these slots and POMDP behaviors, dropping the old policies.
  /// @throws InputError naming the file, or an attribute or behavior without models.
  void Load(const std::filesystem::path& dir, const std::vector<std::string>& attributes,
            const std::vector<std::string>& behaviors);

  /// The fused classifier of attribute slot `slot` for POMDP behavior `behavior`.
  const learn::FusedClassifier* classifier(int slot, int behavior) const {
    return classifiers_[slot][behavior];
  }

  /// A query's POMDP and policy (the loop's options, this generation's delta, the initial
  /// belief over y `prior`, empty: uniform), solved once unless the strategy is random; its
  /// file policies/<a+b>.alpha is the cache a restarted session reads.
  const QueryPolicy& Policy(const std::vector<int>& slots, const plan::LoopOptions& loop,
                            double delta, const std::vector<double>& prior);

  /// Theta of the attributes `slots` per behavior ({attribute: {behavior: {tp, fp, fn, tn,
  /// kappa, n_labeled}}}), as a label's reply shows it.
  nlohmann::json ThetaOf(const std::vector<int>& slots) const;

 private:
  std::filesystem::path dir_;
  std::vector<std::string> attributes_;  // the slots
  std::vector<std::string> behaviors_;   // POMDP behavior order
  learn::ModelSet models_;
  learn::ObservationModel theta_;
  std::vector<std::vector<const learn::FusedClassifier*>> classifiers_;  // [slot][behavior]
  std::map<std::vector<int>, QueryPolicy> policies_;
};

}  // namespace onral::session
