#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "plan/experiment/strategy_rules.h"
#include "session/trial_features.h"

namespace onral::session {

/// One performed action of the pending query; `rows` are what it sensed (none: failed).
struct Step {
  std::string action, observation;
  std::string trial_dir;
  TrialKey key;
  bool sensed = false;
  std::vector<std::vector<double>> rows;  // per modality of the behavior, empty: absent
};

/// The query being answered: its attributes, belief, x and cost so far, and what comes next.
struct PendingQuery {
  int index = 0;  // queries before this one (the random stream of Random Legal's draws)
  std::string object;
  std::vector<int> slots;  // attribute slots, ascending (the model's attribute order)
  int state = 0;  // x as a state index of the model (y = 0 stands for every y: legality and moves
                  // depend on x)
  std::vector<double> belief;
  double cost = 0;
  int next_action = -1;  // behavior awaited; -1: answered, awaiting the label
  int answer = -1;
  bool forced = false;
  std::vector<Step> steps;
};

/// Everything session.json holds; the instances themselves are in instances.jsonl.
struct SessionState {
  std::string dataset_dir;
  std::string strategy;           // the loop's strategy the state was started with
  int generation = 0;             // models and Theta: state/gen_<generation>/
  double delta = 0;               // IE's delta of this generation's models
  std::size_t num_instances = 0;  // committed lines of instances.jsonl
  std::uintmax_t journal_bytes = 0;
  int labeled_since_retrain = 0;
  std::set<int> changed;  // attribute slots whose labeled data changed since the last retraining
  int num_queries = 0, num_labeled = 0, num_correct = 0;
  std::optional<PendingQuery> pending;
  nlohmann::json last_retrain;  // what the last retraining did (null before the first)
  // kItrsCalibrated (as the loop keeps them): the labeled queries its reliability is fitted
  // on; the (object, slot) pairs queried before the last retraining and since; the labels
  // the current generation's classifiers were trained on; the fitted reliability.
  std::vector<plan::LabeledTrial> fit_trials;
  std::set<std::pair<std::string, int>> earlier_queries, batch_queries;
  plan::ObjectLabels trained_labels;
  double reliability = 1;
};

/// session.json's content (format "onral-session 1"), the pending query's steps with their rows.
nlohmann::json StateToJson(const SessionState& state);

/// The inverse of StateToJson(). @throws std::runtime_error on another format, nlohmann's
/// exceptions on a missing field or one of the wrong type.
SessionState StateFromJson(const nlohmann::json& json);

/// Checks what `state` says against the dataset it belongs to (`num_attributes` slots,
/// `num_behaviors` POMDP behaviors): every slot, behavior, observation and answer in range, the
/// pending query's attributes ascending, labels in {-1, 0, 1}, counts not negative.
/// @throws std::runtime_error naming the field.
void CheckState(const SessionState& state, std::size_t num_attributes, std::size_t num_behaviors);

}  // namespace onral::session
