#pragma once

// The strategies' rules beyond the policy's step (ChooseLoopStep()), shared by the loop and by
// live sessions so that both choose alike: Random Legal's draw, the robot's base rates and
// kItrsCalibrated's tie rule, its choice of trials to fit on and its tempered Theta.

#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "learn/dataset.h"
#include "learn/observation_model.h"
#include "plan/experiment/loop.h"
#include "plan/pomdp.h"

namespace onral::plan {

/// Per object, per attribute slot: its label among the robot's instances (-1: none).
using ObjectLabels = std::map<std::string, std::vector<std::int8_t>>;

/// The labels of `dataset`'s objects for the attributes `attribute_indices` (dataset indices,
/// in slot order); a later instance's label overrides an earlier one's.
ObjectLabels LabeledObjects(const learn::Dataset& dataset,
                            const std::vector<int>& attribute_indices);

/// P(y) of a query (slots, ascending; 2^N values, bit i = query[i]) from the objects labeled
/// for all of its attributes: add-one smoothed joint counts.
std::vector<double> BaseRates(const ObjectLabels& labels, const std::vector<int>& query);

/// kItrsCalibrated's report: among the values of y whose belief `y` ties with `answer`'s
/// (within rounding), the one with the highest base rate (`base_rates`, called only on a tie);
/// `answer` when none ties.
int BreakTie(const std::vector<double>& y, int answer,
             const std::function<std::vector<double>()>& base_rates);

/// Seconds per behavior of `behaviors`: its own entry of `costs`, else its role's
/// (BehaviorRole()). @throws std::out_of_range where neither is there (callers check first).
std::vector<double> BehaviorCosts(const std::map<std::string, double>& costs,
                                  const std::vector<std::string>& behaviors);

/// Random Legal's step: a behavior legal in x = `state`, drawn uniformly with one draw of
/// `rng`; -1 when none is legal or the drawn one (cost `costs[a]`) would take the exploration
/// cost past `budget_seconds`.
int RandomLegalAction(const Pomdp& pomdp, int state, double cost, double budget_seconds,
                      const std::vector<double>& costs, std::mt19937_64* rng);

/// A training trial and its feedback, as FitReliability() reads it.
struct LabeledTrial {
  std::vector<int> query;                         // attribute slots
  std::vector<std::pair<int, int>> observations;  // (POMDP behavior, z bits) of each success
  int answer = 0;
  bool correct = false;
};

/// Whether a labeled training trial on `object` for `query` enters kItrsCalibrated's fit
/// (under fit_on_unseen_objects): the classifiers that answered it were trained on no label of
/// the object for the query (`trained`: the labels they were trained on), and no earlier batch
/// queried the object for these attributes (`earlier`: (object, slot) pairs). N > 1 labels only
/// right answers; without the second rule the objects answered wrong would stay unseen and
/// weigh ever more in the fit, unlike a test object.
bool FirstEncounter(const ObjectLabels& trained,
                    const std::set<std::pair<std::string, int>>& earlier, const std::string& object,
                    const std::vector<int>& query);

/// kItrsCalibrated's initial belief over y of `query`: its base rates under
/// `parts.base_rate_prior`, else uniform.
std::vector<double> CalibratedPrior(const LoopOptions::Calibrated& parts,
                                    const ObjectLabels& labels, const std::vector<int>& query);

/// kItrsCalibrated's Theta and the reliability it is tempered by.
struct CalibratedTheta {
  learn::ObservationModel theta;
  double reliability = 1;
};

/// kItrsCalibrated's Theta from the untempered `theta`: shrunk across behaviors when
/// `parts.shrink_theta`, then tempered by FitReliability() over `trials` (attribute slots name
/// `attributes`, behaviors `behaviors`; each trial's prior CalibratedPrior() of `labels`), or
/// by 1 without `parts.fit_reliability`.
CalibratedTheta CalibrateTheta(const learn::ObservationModel& theta,
                               const std::vector<LabeledTrial>& trials,
                               const LoopOptions::Calibrated& parts, const ObjectLabels& labels,
                               const std::vector<std::string>& attributes,
                               const std::vector<std::string>& behaviors);

}  // namespace onral::plan
