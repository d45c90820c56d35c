// The robot's learning in the loop: pretraining, the training batches and their feedback, and
// after each the classifiers retrained, Theta rebuilt and (kItrsCalibrated) tempered.
#include <algorithm>
#include <array>

#include "common/check.h"
#include "learn/artefacts.h"
#include "learn/cross_validation.h"
#include "plan/experiment/loop_runner.h"

namespace onral::plan::internal {

std::vector<std::int8_t> LoopRunner::TruthLabels(const std::string& object) const {
  const auto& truth = library_.truth.at(object);
  std::vector<std::int8_t> labels;
  for (int index : recorded_attribute_) labels.push_back(truth[index]);
  return labels;
}

// Adds what a trial sensed to the robot's dataset with `labels` (per slot, -1 unknown).
void LoopRunner::AddCollected(const std::string& object, const Collected& c,
                              const std::vector<std::int8_t>& labels) {
  const auto& data = recorded_.behaviors[c.behavior];
  if (options_.merge_repeated_recordings) {
    const auto key = std::make_tuple(c.behavior, object, data.trial[c.instance]);
    const auto it = instance_of_.find(key);
    if (it != instance_of_.end()) {
      auto& robot = robot_.behaviors[c.behavior];
      for (std::size_t a = 0; a < labels.size(); ++a) {
        if (labels[a] >= 0) robot.labels[a][it->second] = labels[a];
      }
      return;
    }
    instance_of_[key] = robot_.behaviors[c.behavior].num_instances();
  }
  std::vector<std::span<const double>> rows(data.modalities.size());
  for (std::size_t m = 0; m < data.modalities.size(); ++m) {
    if (data.present[m][c.instance]) rows[m] = data.row(m, c.instance);
  }
  learn::AddInstance(&robot_.behaviors[c.behavior], object, data.trial[c.instance], rows, labels);
}

void LoopRunner::Pretrain(LoopResult* result) {
  std::mt19937_64 rng(DeriveSeed(options_.seed, kPretrainStream, 0));
  double seconds = 0;
  for (const auto& object : result->pretraining_objects) {
    auto labels = TruthLabels(object);
    if (options_.pretraining == LoopOptions::Pretraining::kQuery) {
      // One query per object, as a trial draws it; only its attributes are labeled.
      const std::vector<int> query = DrawAttributes(object, &rng);
      for (std::size_t a = 0; a < labels.size(); ++a) {
        if (std::find(query.begin(), query.end(), static_cast<int>(a)) == query.end())
          labels[a] = -1;
      }
    }
    for (std::size_t b = 0; b < behaviors_.size(); ++b) {
      seconds += Cost(b);
      const DrawnTrial drawn = DrawTrial(library_, recorded_behavior_[b], object, &rng);
      if (drawn.instance < 0) continue;
      AddCollected(object, {recorded_behavior_[b], static_cast<std::size_t>(drawn.instance)},
                   labels);
    }
  }
  result->pretraining_cost_hours = seconds / 3600;
}

// Runs one training batch; returns the attributes whose labeled data changed.
std::set<int> LoopRunner::TrainBatch(int batch, LoopResult* result, double* training_seconds) {
  const int count = options_.trials_per_batch;
  std::vector<TrialDraw> draws(count);
  std::vector<std::uint64_t> seeds(count);
  for (int t = 0; t < count; ++t) {
    const std::uint64_t index = static_cast<std::uint64_t>(batch - 1) * count + t;
    std::mt19937_64 rng(DeriveSeed(options_.seed, kTrainStream, index));
    draws[t] = DrawQuery(training_objects_, &rng);
    seeds[t] = rng();
  }
  double solve_seconds = 0;
  PreparePolicies(draws, &solve_seconds);
  std::vector<std::vector<Collected>> collected(count);
  std::vector<TrialLog> logs = RunTrials(draws, seeds, &collected);
  std::set<int> changed;
  for (int t = 0; t < count; ++t) {
    TrialLog& log = logs[t];
    log.phase = "train";
    log.batch = batch - 1;
    log.index = (batch - 1) * count + t;
    *training_seconds += log.cost;
    LearnFromTrial(draws[t], log, &collected[t], &changed);
    result->trials.push_back(std::move(log));
  }
  for (const auto& d : draws) {
    for (int a : d.query) earlier_queries_.insert({d.object, a});
  }
  return changed;
}

// The feedback of one training trial: what it sensed joins the robot's dataset with the labels
// the feedback gives (N = 1 the truth; N > 1 the values only when the answer was right), and
// `changed` gains the attributes that got a label.
void LoopRunner::LearnFromTrial(const TrialDraw& draw, const TrialLog& log,
                                std::vector<Collected>* collected, std::set<int>* changed) {
  const std::vector<std::int8_t> labels =
      FeedbackLabels(draw.query, log.truth, log.correct, attributes_.size());
  // Every trial's feedback counts: a wrong N = 2 answer says which y it was not. Unseen: see
  // FirstEncounter().
  const bool unseen = FirstEncounter(object_labels_, earlier_queries_, log.object, draw.query);
  if (options_.strategy == Strategy::kItrsCalibrated &&
      (unseen || !options_.calibrated.fit_on_unseen_objects)) {
    labeled_trials_.push_back(Labeled(draw, log));
  }
  // Frozen perception: what the trial sensed is not kept.
  if (options_.strategy == Strategy::kRandomLegalOffline) collected->clear();
  for (const auto& c : *collected) {
    AddCollected(log.object, c, labels);
    for (int i = 0; i < n_; ++i) {
      if (labels[draw.query[i]] >= 0) changed->insert(draw.query[i]);
    }
  }
}

LabeledTrial LoopRunner::Labeled(const TrialDraw& draw, const TrialLog& log) const {
  LabeledTrial trial;
  trial.query = draw.query;
  trial.answer = log.answer;
  trial.correct = log.correct;
  for (std::size_t k = 0; k < log.observations.size(); ++k) {
    if (log.recorded_trials[k] < 0) continue;
    int z = 0;
    for (int i = 0; i < n_; ++i) z |= (log.observations[k][2 + i] == '1') << i;
    const int behavior = static_cast<int>(
        std::find(behaviors_.begin(), behaviors_.end(), log.actions[k]) - behaviors_.begin());
    trial.observations.push_back({behavior, z});
  }
  return trial;
}

// After pretraining and each batch: the classifiers of the `changed` attributes retrained,
// Theta rebuilt, the cached policies dropped.
void LoopRunner::Retrain(const std::set<int>& changed) {
  policies_.clear();
  RecordObjectLabels();
  if (!changed.empty()) TrainClassifiers(changed);
  UpdateTheta();
}

void LoopRunner::RecordObjectLabels() {
  std::vector<int> slots(attributes_.size());
  for (std::size_t a = 0; a < slots.size(); ++a) slots[a] = static_cast<int>(a);
  object_labels_ = LabeledObjects(robot_, slots);
}

// Cross-validates and trains the `changed` attributes' classifiers on the robot's dataset.
void LoopRunner::TrainClassifiers(const std::set<int>& changed) {
  const std::vector<int> indices(changed.begin(), changed.end());
  learn::CrossValidationResult cv = learn::CrossValidate(robot_, indices, options_.learn);
  auto models =
      std::make_shared<learn::ModelSet>(learn::TrainModels(robot_, indices, cv, options_.learn));
  for (std::size_t s = 0; s < indices.size(); ++s) {
    const int a = indices[s];
    scores_[a].clear();
    for (const auto& score : cv.behaviors) {
      if (score.attribute == attributes_[a]) scores_[a].push_back(score);
    }
    owners_[a] = models;  // keeps the classifiers below alive
    predictions_.Clear(a);
    classifiers_[a].assign(behaviors_.size(), nullptr);
    for (std::size_t b = 0; b < behaviors_.size(); ++b) {
      const int mb = models->BehaviorIndex(behaviors_[b]);
      ONRAL_CHECK(mb >= 0);
      classifiers_[a][b] = &models->fused[mb][s];
    }
  }
}

// Theta from every attribute's latest scores; kItrsCalibrated's shrunk and tempered by the
// reliability its labeled training trials show.
void LoopRunner::UpdateTheta() {
  learn::CrossValidationResult merged;
  for (const auto& scores : scores_)
    merged.behaviors.insert(merged.behaviors.end(), scores.begin(), scores.end());
  theta_ = learn::BuildObservationModel(robot_, merged, attributes_);
  if (options_.strategy == Strategy::kItrsCalibrated) {
    CalibratedTheta calibrated = CalibrateTheta(theta_, labeled_trials_, options_.calibrated,
                                                object_labels_, attributes_, behaviors_);
    theta_ = std::move(calibrated.theta);
    reliability_ = calibrated.reliability;
  }
}

// The initial belief of kItrsCalibrated's query.
std::vector<double> LoopRunner::Prior(const std::vector<int>& query) const {
  return CalibratedPrior(options_.calibrated, object_labels_, query);
}

}  // namespace onral::plan::internal
