#include "session/labelling.h"

#include <cstdint>

#include "plan/experiment/recorded_trials.h"

namespace onral::session {
using nlohmann::json;

LabelOutcome LabelQuery(const PendingQuery& query, int truth,
                        const std::vector<std::string>& attributes, bool always_learn) {
  LabelOutcome outcome;
  outcome.correct = truth == query.answer;
  const std::vector<std::int8_t> slot_labels =
      plan::FeedbackLabels(query.slots, truth, outcome.correct, attributes.size(), always_learn);
  outcome.labels = json::object();
  for (std::size_t a = 0; a < attributes.size(); ++a) {
    if (slot_labels[a] >= 0) outcome.labels[attributes[a]] = static_cast<int>(slot_labels[a]);
  }
  // As the loop: an attribute changes when a sensed instance got its label.
  for (int a : query.slots) {
    if (slot_labels[a] >= 0) outcome.learned.insert(a);
  }
  for (const auto& step : query.steps) {
    if (!step.sensed) continue;
    outcome.records.push_back({{"behavior", step.key.behavior},
                               {"object", step.key.object},
                               {"trial", step.key.trial},
                               {"trial_dir", step.trial_dir},
                               {"labels", outcome.labels},
                               {"rows", step.rows}});
  }
  return outcome;
}

int RetrainBatch(int batch, const plan::LoopOptions& loop, std::size_t num_queried) {
  if (batch > 0) return batch;
  if (loop.trials_per_batch > 0) return loop.trials_per_batch;
  return num_queried == 1 ? 40 : 50;
}

learn::LearnOptions RetrainOptions(const plan::LoopOptions& loop, int num_threads) {
  learn::LearnOptions learn = loop.learn;
  learn.num_threads = num_threads;
  learn.folds.seed = plan::DeriveSeed(loop.seed, 0, 0);  // the loop's fold seed
  return learn;
}

}  // namespace onral::session
