#include "session/query_steps.h"

#include <algorithm>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/csv.h"
#include "plan/belief.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/onral_model.h"
#include "session/requests.h"
#include "session/trial_features.h"

namespace onral::session {
namespace {

// Random Legal's stream in a session (the loop's streams are 1 to 5).
constexpr std::uint64_t kSessionRandomStream = 6;

}  // namespace

void ChooseNextStep(const QueryPolicy& query, const plan::LoopOptions& loop,
                    const std::vector<double>& costs, const plan::ObjectLabels& trained,
                    PendingQuery* pending) {
  plan::LoopOptions run = loop;  // the loop's limits of a trial of N attributes
  run.attributes_per_query = static_cast<int>(pending->slots.size());
  plan::ApplyRunDefaults(&run);
  const int steps = static_cast<int>(pending->steps.size());
  plan::LoopStep next;
  if (plan::IsRandom(loop.strategy)) {
    std::mt19937_64 rng(
        plan::DeriveSeed(plan::DeriveSeed(loop.seed, kSessionRandomStream, pending->index), 0,
                         static_cast<std::uint64_t>(steps)));
    next.action = plan::RandomLegalAction(*query.pomdp, pending->state, pending->cost,
                                          run.budget_seconds, costs, &rng);
    if (next.action < 0) {
      const auto y = plan::MarginalY(pending->belief, static_cast<int>(pending->slots.size()));
      next.answer = static_cast<int>(std::max_element(y.begin(), y.end()) - y.begin());
      next.forced = true;
    }
  } else {
    next = plan::ChooseLoopStep(*query.pomdp, query.policy, pending->belief, pending->state, steps,
                                pending->cost, run.max_steps, run.max_trial_seconds);
    if (next.action < 0 && loop.strategy == plan::Strategy::kItrsCalibrated) {
      next.answer =
          plan::BreakTie(plan::MarginalY(pending->belief, static_cast<int>(pending->slots.size())),
                         next.answer, [&] { return plan::BaseRates(trained, pending->slots); });
    }
  }
  pending->next_action = next.action;
  pending->answer = next.answer;
  pending->forced = next.forced;
}

int SenseTrial(const std::filesystem::path& trial_dir, const std::string& object,
               const learn::BehaviorData& data,
               const std::vector<const learn::FusedClassifier*>& classifiers,
               const std::filesystem::path& work_dir, int num_threads, Step* step) {
  TrialKey key;
  TrialFeatures features;
  try {
    key = ParseTrialDir(trial_dir);
    if (key.object != object) {
      throw RequestError("observed: field 'trial_dir': " + trial_dir.string() + " is a trial of " +
                         key.object + ", the query is on " + object);
    }
    if (key.behavior != step->action) {
      throw RequestError("observed: field 'trial_dir': " + trial_dir.string() + " is a trial of " +
                         key.behavior + ", the action awaited is " + step->action);
    }
    features = ExtractTrial(trial_dir, key, data.modalities, data.widths, work_dir, num_threads);
  } catch (const InputError& e) {
    throw RequestError(std::string("observed: ") + e.what());
  }
  plan::DrawnTrial drawn;
  drawn.instance = 0;
  for (const auto& row : features.rows) drawn.rows.emplace_back(row.data(), row.size());
  const int observation = plan::ObserveTrial(classifiers, drawn);
  step->sensed = true;
  step->trial_dir = trial_dir.string();
  step->key = key;
  step->rows = std::move(features.rows);
  return observation;
}

void RecordStep(const QueryPolicy& query, double seconds, int observation, Step step,
                PendingQuery* pending) {
  const int action = pending->next_action;
  if (step.sensed) pending->state = plan::LoopSuccessorState(*query.pomdp, action, pending->state);
  pending->cost += seconds;
  step.observation = query.pomdp->observation_name(observation);
  // P(z | b, a) > 0 always with smoothed Theta; keep the belief rather than divide by 0 (as the
  // loop).
  if (plan::ObservationProbability(*query.pomdp, pending->belief, action, observation) > 0) {
    pending->belief = plan::UpdateBelief(*query.pomdp, pending->belief, action, observation);
  }
  pending->steps.push_back(std::move(step));
}

std::vector<std::pair<int, int>> SensedObservations(const PendingQuery& query,
                                                    const std::vector<std::string>& behaviors) {
  std::vector<std::pair<int, int>> observations;
  const int n = static_cast<int>(query.slots.size());
  for (const auto& step : query.steps) {
    if (!step.sensed || step.observation.rfind("z_", 0) != 0) continue;
    int z = 0;  // "z_<bits>", bit i = slot i
    for (int i = 0; i < n; ++i) z |= (step.observation[2 + i] == '1') << i;
    const auto behavior = std::find(behaviors.begin(), behaviors.end(), step.action);
    observations.push_back({static_cast<int>(behavior - behaviors.begin()), z});
  }
  return observations;
}

nlohmann::json StepReply(const PendingQuery& p, const std::vector<std::string>& attributes,
                         const std::vector<std::string>& behaviors) {
  using nlohmann::json;
  if (p.next_action >= 0) return {{"action", behaviors[p.next_action]}};
  const int n = static_cast<int>(p.slots.size());
  const std::vector<double> y = plan::MarginalY(p.belief, n);
  json answer = json::object(), belief = json::object(), steps = json::array();
  for (int i = 0; i < n; ++i) {
    double marginal = 0;
    for (std::size_t v = 0; v < y.size(); ++v) marginal += ((v >> i) & 1) ? y[v] : 0.0;
    answer[attributes[p.slots[i]]] = ((p.answer >> i) & 1) == 1;
    belief[attributes[p.slots[i]]] = marginal;
  }
  for (const auto& s : p.steps)
    steps.push_back({{"action", s.action}, {"observation", s.observation}});
  return {{"answer", answer}, {"belief", belief}, {"forced", p.forced}, {"steps", steps}};
}

}  // namespace onral::session
