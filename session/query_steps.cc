#include "session/query_steps.h"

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

// The loop's limits of a trial of N attributes (LoopOptions defaults resolved as it does).
std::pair<int, double> Limits(const plan::LoopOptions& loop, int n) {
  const double budget = loop.budget_seconds > 0 ? loop.budget_seconds : (n == 1 ? 50 : 80);
  const double seconds = loop.max_trial_seconds > 0 ? loop.max_trial_seconds : 4 * budget;
  return {loop.max_steps, seconds};
}

// A behavior's cost: its own, else its role's (LiveDataset checked that one is there).
double Cost(const plan::LoopOptions& loop, const std::string& behavior) {
  auto it = loop.costs.find(behavior);
  if (it == loop.costs.end()) it = loop.costs.find(plan::BehaviorRole(behavior));
  return it->second;
}

}  // namespace

void ChooseNextStep(const QueryPolicy& query, const plan::LoopOptions& loop,
                    PendingQuery* pending) {
  const auto [max_steps, max_seconds] = Limits(loop, static_cast<int>(pending->slots.size()));
  const plan::LoopStep next = plan::ChooseLoopStep(
      *query.pomdp, query.policy, pending->belief, pending->state,
      static_cast<int>(pending->steps.size()), pending->cost, max_steps, max_seconds);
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

void RecordStep(const QueryPolicy& query, const plan::LoopOptions& loop, int observation, Step step,
                PendingQuery* pending) {
  const int action = pending->next_action;
  if (step.sensed) pending->state = plan::LoopSuccessorState(*query.pomdp, action, pending->state);
  pending->cost += Cost(loop, step.action);
  step.observation = query.pomdp->observation_name(observation);
  // P(z | b, a) > 0 always with smoothed Theta; keep the belief rather than divide by 0 (as the
  // loop).
  if (plan::ObservationProbability(*query.pomdp, pending->belief, action, observation) > 0) {
    pending->belief = plan::UpdateBelief(*query.pomdp, pending->belief, action, observation);
  }
  pending->steps.push_back(std::move(step));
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
