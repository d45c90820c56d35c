#include "plan/experiment_config.h"

#include <set>
#include <stdexcept>

#include "common/csv.h"
#include "plan/onral_model.h"

namespace onral::plan {
namespace {

template <typename T>
void Get(const nlohmann::json& json, const std::string& key, const std::string& name, T* value) {
  if (!json.contains(key)) return;
  try {
    *value = json.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(name + ": key '" + key + "': " + e.what());
  }
}

void CheckKeys(const nlohmann::json& json, const std::set<std::string>& known, const std::string& name) {
  if (!json.is_object()) throw InputError(name + ": expected a JSON object");
  for (const auto& [key, value] : json.items()) {
    if (!known.count(key)) throw InputError(name + ": unknown key '" + key + "'");
  }
}

}  // namespace

void ApplyOverrides(nlohmann::json* json, const std::vector<std::string>& overrides) {
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument("override '" + o + "': expected key=value");
    const std::string key = o.substr(0, eq), text = o.substr(eq + 1);
    nlohmann::json value = nlohmann::json::parse(text, nullptr, false);
    if (value.is_discarded()) value = text;
    nlohmann::json* node = json;
    std::size_t start = 0;
    for (std::size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
      node = &(*node)[key.substr(start, dot - start)];
    }
    (*node)[key.substr(start)] = value;
  }
}

ExperimentConfig ParseExperimentConfig(const nlohmann::json& json, const std::string& name) {
  CheckKeys(json,
            {"dataset", "dataset_dir", "strategy", "attributes_per_query", "num_batches", "trials_per_batch",
             "num_test_trials", "budget_seconds", "max_steps", "max_trial_seconds", "discount",
             "failure_probability", "report_reward", "alpha", "beta", "delta", "costs", "seeds", "solver",
             "learn", "keep_test_trials", "merge_repeated_recordings", "comment"},
            name);
  ExperimentConfig config;
  config.json = json;
  Get(json, "dataset", name, &config.dataset);
  if (config.dataset.empty()) throw InputError(name + ": key 'dataset' is required");
  std::string dir = "out/" + config.dataset;
  Get(json, "dataset_dir", name, &dir);
  config.dataset_dir = dir;
  LoopOptions& loop = config.loop;
  std::string strategy = "itrs";
  Get(json, "strategy", name, &strategy);
  try {
    loop.strategy = StrategyFromString(strategy);
  } catch (const std::invalid_argument& e) {
    throw InputError(name + ": key 'strategy': " + e.what());
  }
  Get(json, "attributes_per_query", name, &loop.attributes_per_query);
  Get(json, "num_batches", name, &loop.num_batches);
  Get(json, "trials_per_batch", name, &loop.trials_per_batch);
  Get(json, "num_test_trials", name, &loop.num_test_trials);
  Get(json, "budget_seconds", name, &loop.budget_seconds);
  Get(json, "max_steps", name, &loop.max_steps);
  Get(json, "merge_repeated_recordings", name, &loop.merge_repeated_recordings);
  Get(json, "max_trial_seconds", name, &loop.max_trial_seconds);
  Get(json, "discount", name, &loop.discount);
  Get(json, "failure_probability", name, &loop.failure_probability);
  Get(json, "report_reward", name, &loop.report_reward);
  Get(json, "alpha", name, &loop.itrs.alpha);
  Get(json, "beta", name, &loop.itrs.beta);
  Get(json, "delta", name, &loop.itrs.delta);
  Get(json, "keep_test_trials", name, &loop.keep_test_trials);
  Get(json, "seeds", name, &config.seeds);
  if (json.contains("costs")) {
    Get(json, "costs", name, &loop.costs);
  } else {
    loop.costs = ReadActionCosts(config.dataset_dir / "costs.csv");
  }
  if (json.contains("solver")) {
    const auto& s = json.at("solver");
    CheckKeys(s, {"target_gap", "max_iterations", "max_seconds"}, name + ": solver");
    Get(s, "target_gap", name, &loop.solver.target_gap);
    Get(s, "max_iterations", name, &loop.solver.max_iterations);
    Get(s, "max_seconds", name, &loop.solver.max_seconds);
  }
  loop.learn.nested_fusion_weights = false;
  if (json.contains("learn")) {
    const auto& l = json.at("learn");
    CheckKeys(l, {"nested_fusion_weights", "num_folds", "svm_c"}, name + ": learn");
    Get(l, "nested_fusion_weights", name, &loop.learn.nested_fusion_weights);
    Get(l, "num_folds", name, &loop.learn.folds.num_folds);
    Get(l, "svm_c", name, &loop.learn.svm.c);
  }
  try {
    loop.Validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(name + ": " + e.what());
  }
  return config;
}

}  // namespace onral::plan
