// The runner of Algorithm 1: its setup, the object split and the batches.
#include "plan/experiment/loop_runner.h"

#include <algorithm>
#include <stdexcept>

#include "common/parallel.h"
#include "plan/onral_model.h"

namespace onral::plan::internal {
namespace {

std::vector<std::size_t> InstanceCounts(const learn::Dataset& dataset) {
  std::vector<std::size_t> counts;
  for (const auto& data : dataset.behaviors) counts.push_back(data.num_instances());
  return counts;
}

}  // namespace

void ParallelFor(int n, int threads, const std::function<void(int)>& fn) {
  RunParallel(static_cast<std::size_t>(std::max(n, 0)), std::max(threads, 1),
              [&](std::size_t i) { fn(static_cast<int>(i)); });
}

LoopRunner::LoopRunner(const learn::Dataset& recorded, const std::vector<std::string>& attributes,
                       const LoopOptions& options)
    : recorded_(recorded),
      attributes_(attributes),
      options_(options),
      library_(BuildTrialLibrary(recorded)),
      predictions_(attributes.size(), InstanceCounts(recorded)) {
  options_.Validate();
  n_ = options_.attributes_per_query;
  ApplyRunDefaults(&options_);
  ResolveAttributes();
  ResolveBehaviors();
  InitRobotDataset();
  classifiers_.assign(attributes_.size(), {});
  owners_.assign(attributes_.size(), nullptr);
  scores_.assign(attributes_.size(), {});
}

void LoopRunner::ResolveAttributes() {
  if (static_cast<int>(attributes_.size()) < n_) {
    throw std::invalid_argument("RunOnralLoop: fewer attributes than attributes_per_query");
  }
  for (const auto& a : attributes_) {
    const int index = recorded_.AttributeIndex(a);
    if (index < 0)
      throw std::invalid_argument("RunOnralLoop: attribute '" + a + "' is not in the dataset");
    recorded_attribute_.push_back(index);
  }
}

// Behaviors: the recorded ones with a known role and a cost.
void LoopRunner::ResolveBehaviors() {
  for (std::size_t b = 0; b < recorded_.behaviors.size(); ++b) {
    const std::string& name = recorded_.behaviors[b].behavior;
    const std::string role = BehaviorRole(name);
    if (!IsKnownRole(role)) continue;
    if (!options_.costs.count(name) && !options_.costs.count(role)) {
      throw std::invalid_argument("RunOnralLoop: no cost for behavior '" + name + "'");
    }
    behaviors_.push_back(name);
    recorded_behavior_.push_back(b);
  }
  if (behaviors_.empty())
    throw std::invalid_argument("RunOnralLoop: no behavior with a known role");
  costs_ = BehaviorCosts(options_.costs, behaviors_);
}

// The robot's dataset: the recorded structure, no instances yet.
void LoopRunner::InitRobotDataset() {
  robot_.attributes = attributes_;
  for (const auto& data : recorded_.behaviors) {
    learn::BehaviorData empty;
    empty.behavior = data.behavior;
    empty.modalities = data.modalities;
    empty.widths = data.widths;
    empty.values.resize(data.modalities.size());
    empty.present.resize(data.modalities.size());
    empty.labels.resize(attributes_.size());
    robot_.behaviors.push_back(std::move(empty));
  }
}

LoopResult LoopRunner::Run(const LoopCallback& callback) {
  LoopResult result;
  result.attributes = attributes_;
  result.behaviors = behaviors_;
  Split(&result);
  Pretrain(&result);
  std::set<int> changed;
  for (int a = 0; a < static_cast<int>(attributes_.size()); ++a) changed.insert(a);
  double training_seconds = 0;
  for (int batch = 0; batch <= options_.num_batches; ++batch) {
    CurvePoint point;
    point.batch = batch;
    if (batch > 0) {
      auto start = Clock::now();
      changed = TrainBatch(batch, &result, &training_seconds);
      point.trial_seconds += SecondsSince(start);
    }
    auto start = Clock::now();
    Retrain(changed);
    point.learn_seconds = SecondsSince(start);
    point.training_cost_hours = training_seconds / 3600;
    Evaluate(batch, &point, &result);
    if (callback) callback(point);
    result.curve.push_back(std::move(point));
  }
  result.final_instances = 0;
  for (const auto& data : robot_.behaviors) result.final_instances += data.num_instances();
  result.num_simulated_steps = steps_;
  if (options_.keep_dataset) result.dataset = robot_;
  return result;
}

void LoopRunner::Split(LoopResult* result) {
  SelectObjects();
  std::mt19937_64 rng(DeriveSeed(options_.seed, kSplitStream, 0));
  std::shuffle(objects_.begin(), objects_.end(), rng);
  const std::size_t third = objects_.size() / 3;
  result->pretraining_objects.assign(objects_.begin(), objects_.begin() + third);
  result->training_objects.assign(objects_.begin() + third, objects_.begin() + 2 * third);
  result->testing_objects.assign(objects_.begin() + 2 * third, objects_.end());
  for (auto* part :
       {&result->pretraining_objects, &result->training_objects, &result->testing_objects}) {
    std::sort(part->begin(), part->end());
  }
  if (options_.auto_delta) options_.itrs.delta = AutoDelta(third);
  if (options_.evaluate_on_validation) SetAsideValidation(result);
  training_objects_ = result->training_objects;
  testing_objects_ = result->testing_objects;
}

// Objects with at least N labeled attributes take part (ISPY32 labels only some attributes
// of each object); their queries are drawn among their labeled attributes.
void LoopRunner::SelectObjects() {
  for (const auto& [object, truth] : library_.truth) {
    int labeled = 0;
    for (int index : recorded_attribute_) labeled += truth[index] >= 0;
    if (labeled >= n_) objects_.push_back(object);
  }
  if (objects_.size() < 3) {
    throw std::invalid_argument("RunOnralLoop: fewer than 3 objects with " + std::to_string(n_) +
                                " labeled attributes");
  }
}

// 1 + the most recordings of one behavior the robot could label: on pretraining and training
// objects (the whole training third, also when part of it validates).
double LoopRunner::AutoDelta(std::size_t third) const {
  const std::set<std::string> labelable(objects_.begin(), objects_.begin() + 2 * third);
  std::size_t most = 0;
  for (std::size_t b : recorded_behavior_) {
    std::size_t count = 0;
    for (const auto& object : recorded_.behaviors[b].object) count += labelable.count(object);
    most = std::max(most, count);
  }
  return static_cast<double>(most + 1);
}

// A seeded third of the training objects (at least one) validates; the rest train.
void LoopRunner::SetAsideValidation(LoopResult* result) const {
  std::vector<std::string> training = result->training_objects;
  std::mt19937_64 pick(DeriveSeed(options_.seed, kValidationStream, 0));
  std::shuffle(training.begin(), training.end(), pick);
  const std::size_t validation = std::max<std::size_t>(1, training.size() / 3);
  if (training.size() < 2)
    throw std::invalid_argument("RunOnralLoop: too few training objects to validate on");
  result->testing_objects.assign(training.begin(), training.begin() + validation);
  result->training_objects.assign(training.begin() + validation, training.end());
  for (auto* part : {&result->training_objects, &result->testing_objects})
    std::sort(part->begin(), part->end());
}

}  // namespace onral::plan::internal
