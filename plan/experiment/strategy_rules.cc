#include "plan/experiment/strategy_rules.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/check.h"
#include "plan/experiment/belief_calibration.h"
#include "plan/onral_model.h"

namespace onral::plan {

ObjectLabels LabeledObjects(const learn::Dataset& dataset,
                            const std::vector<int>& attribute_indices) {
  ObjectLabels objects;
  for (const auto& data : dataset.behaviors) {
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      auto& labels = objects.try_emplace(data.object[i], attribute_indices.size(), std::int8_t{-1})
                         .first->second;
      for (std::size_t s = 0; s < attribute_indices.size(); ++s) {
        const std::int8_t label = data.labels[attribute_indices[s]][i];
        if (label >= 0) labels[s] = label;
      }
    }
  }
  return objects;
}

std::vector<double> BaseRates(const ObjectLabels& labels, const std::vector<int>& query) {
  const int Y = 1 << query.size();
  std::vector<double> counts(Y, 1.0);
  double total = Y;
  for (const auto& [object, values] : labels) {
    int y = 0;
    bool all = true;
    for (std::size_t k = 0; k < query.size(); ++k) {
      all = all && values[query[k]] >= 0;
      if (values[query[k]] == 1) y |= 1 << k;
    }
    if (all) counts[y] += 1, total += 1;
  }
  for (double& c : counts) c /= total;
  return counts;
}

int BreakTie(const std::vector<double>& y, int answer,
             const std::function<std::vector<double>()>& base_rates) {
  const double top = y[answer];
  std::vector<double> rates;
  int best = answer;
  for (int v = 0; v < static_cast<int>(y.size()); ++v) {
    if (v == answer || std::abs(y[v] - top) > 1e-9 * top) continue;
    if (rates.empty()) rates = base_rates();
    if (rates[v] > rates[best]) best = v;
  }
  return best;
}

std::vector<double> BehaviorCosts(const std::map<std::string, double>& costs,
                                  const std::vector<std::string>& behaviors) {
  std::vector<double> seconds;
  for (const auto& name : behaviors) {
    auto it = costs.find(name);
    seconds.push_back(it != costs.end() ? it->second : costs.at(BehaviorRole(name)));
  }
  return seconds;
}

int RandomLegalAction(const Pomdp& pomdp, int state, double cost, double budget_seconds,
                      const std::vector<double>& costs, std::mt19937_64* rng) {
  std::uniform_int_distribution<int> any;
  std::vector<int> legal;
  for (int a = 0; a < static_cast<int>(costs.size()); ++a) {
    if (pomdp.legal(state, a)) legal.push_back(a);
  }
  if (legal.empty()) return -1;
  const int a = legal[any(*rng) % legal.size()];
  return cost + costs[a] <= budget_seconds ? a : -1;
}

bool FirstEncounter(const ObjectLabels& trained,
                    const std::set<std::pair<std::string, int>>& earlier, const std::string& object,
                    const std::vector<int>& query) {
  const auto known = trained.find(object);
  const bool no_label =
      known == trained.end() ||
      std::none_of(query.begin(), query.end(), [&](int a) { return known->second[a] >= 0; });
  return no_label && std::none_of(query.begin(), query.end(), [&](int a) {
           return earlier.count({object, a}) > 0;
         });
}

std::vector<double> CalibratedPrior(const LoopOptions::Calibrated& parts,
                                    const ObjectLabels& labels, const std::vector<int>& query) {
  if (parts.base_rate_prior) return BaseRates(labels, query);
  return std::vector<double>(std::size_t{1} << query.size(), 1.0 / (1 << query.size()));
}

CalibratedTheta CalibrateTheta(const learn::ObservationModel& theta,
                               const std::vector<LabeledTrial>& trials,
                               const LoopOptions::Calibrated& parts, const ObjectLabels& labels,
                               const std::vector<std::string>& attributes,
                               const std::vector<std::string>& behaviors) {
  const learn::ObservationModel shrunk = parts.shrink_theta ? ShrinkObservationModel(theta) : theta;
  std::vector<LabeledEvidence> evidence;
  for (const auto& trial : trials) {
    LabeledEvidence e;
    e.prior = CalibratedPrior(parts, labels, trial.query);
    e.answer = trial.answer;
    e.correct = trial.correct;
    for (const auto& [behavior, z] : trial.observations) {
      std::vector<std::array<double, 2>> per_attribute;
      for (std::size_t i = 0; i < trial.query.size(); ++i) {
        const auto* entry = shrunk.Find(attributes[trial.query[i]], behaviors[behavior]);
        ONRAL_CHECK(entry != nullptr);
        const bool zi = (z >> i) & 1;
        per_attribute.push_back({entry->Probability(false, zi), entry->Probability(true, zi)});
      }
      e.likelihoods.push_back(std::move(per_attribute));
    }
    evidence.push_back(std::move(e));
  }
  CalibratedTheta out;
  out.reliability = parts.fit_reliability ? FitReliability(evidence) : 1.0;
  out.theta = TemperObservationModel(shrunk, out.reliability);
  return out;
}

}  // namespace onral::plan
