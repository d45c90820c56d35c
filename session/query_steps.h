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

/// The pending query's next action or answer, as the loop's trials choose (ChooseLoopStep():
/// the policy at the belief, the most likely y past the step and time limits).
void ChooseNextStep(const QueryPolicy& query, const plan::LoopOptions& loop, PendingQuery* pending);

/// Extracts the trial `trial_dir` (of `object`, step->action) through extract's cache in
/// `work_dir`, fills `step`, returns ObserveTrial()'s observation. @throws RequestError.
int SenseTrial(const std::filesystem::path& trial_dir, const std::string& object,
               const learn::BehaviorData& data,
               const std::vector<const learn::FusedClassifier*>& classifiers,
               const std::filesystem::path& work_dir, int num_threads, Step* step);

/// The awaited action done, as the loop records it: x moves (unless it failed), its cost is
/// added, the belief updated with `observation` (none: failed), `step` appended.
void RecordStep(const QueryPolicy& query, const plan::LoopOptions& loop, int observation, Step step,
                PendingQuery* pending);

/// The reply after a step: {"action"} awaited, or the answer with the marginal belief of each
/// attribute, whether it was forced, and the steps.
nlohmann::json StepReply(const PendingQuery& pending, const std::vector<std::string>& attributes,
                         const std::vector<std::string>& behaviors);

}  // namespace onral::session
