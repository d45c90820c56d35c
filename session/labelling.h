#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "plan/experiment/loop.h"
#include "session/session_state.h"

namespace onral::session {

/// What the true labels of an answered query teach, by the loop's rule (FeedbackLabels()).
struct LabelOutcome {
  bool correct = false;
  nlohmann::json labels;  // {attribute: 0|1} each sensed instance gets; empty: nothing learned
  std::set<int> learned;  // slots whose labeled data an added instance changes
  std::vector<nlohmann::json> records;  // instances.jsonl's records, one per sensed step
};

/// The outcome of labeling `query` (answered) with `truth` (bit i: slot i's value), slots of
/// `attributes`; `always_learn`: for N > 1, learn from wrong answers too.
LabelOutcome LabelQuery(const PendingQuery& query, int truth,
                        const std::vector<std::string>& attributes, bool always_learn);

/// Labeled queries after which the session retrains: `batch` when set, else the loop's
/// trials_per_batch, else the experiments' 40 for N = 1 and 50 for N > 1 (N: `num_queried`).
int RetrainBatch(int batch, const plan::LoopOptions& loop, std::size_t num_queried);

/// The learn options of a session's retraining: the loop's, with the loop's fold seed.
learn::LearnOptions RetrainOptions(const plan::LoopOptions& loop, int num_threads);

}  // namespace onral::session
