#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "learn/dataset.h"
#include "learn/models.h"
#include "plan/experiment/loop.h"
#include "session/generation.h"
#include "session/session_state.h"

namespace onral::session {

/// The pending query's next action or answer, as the loop's trials choose for its strategy:
/// POMDP strategies by ChooseLoopStep() (the policy at the belief, the most likely y past the
/// step and time limits; kItrsCalibrated breaks a tie with the base rates of `trained`, the
/// labels its classifiers were trained on); the random ones by RandomLegalAction() within the
/// budget (`costs`: seconds per POMDP behavior), each draw seeded by the loop's seed, the
/// query's index and the step, so that a resumed session draws the same.
void ChooseNextStep(const QueryPolicy& query, const plan::LoopOptions& loop,
                    const std::vector<double>& costs, const plan::ObjectLabels& trained,
                    PendingQuery* pending);

/// Extracts the trial `trial_dir` (of `object`, step->action) through extract's cache in
/// `work_dir`, fills `step`, returns ObserveTrial()'s observation. @throws RequestError.
int SenseTrial(const std::filesystem::path& trial_dir, const std::string& object,
               const learn::BehaviorData& data,
               const std::vector<const learn::FusedClassifier*>& classifiers,
               const std::filesystem::path& work_dir, int num_threads, Step* step);

/// The awaited action done, as the loop records it: x moves (unless it failed), its cost
/// (`seconds`) is added, the belief updated with `observation` (none: failed), `step` appended.
void RecordStep(const QueryPolicy& query, double seconds, int observation, Step step,
                PendingQuery* pending);

/// The (POMDP behavior, z bits) of each sensed step of `query`, as kItrsCalibrated's fit reads
/// a trial (`behaviors`: the POMDP's behavior order).
std::vector<std::pair<int, int>> SensedObservations(const PendingQuery& query,
                                                    const std::vector<std::string>& behaviors);

/// The reply after a step: {"action"} awaited, or the answer with the marginal belief of each
/// attribute, whether it was forced, and the steps.
nlohmann::json StepReply(const PendingQuery& pending, const std::vector<std::string>& attributes,
                         const std::vector<std::string>& behaviors);

}  // namespace onral::session
