#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "plan/onral_loop.h"

namespace onral::plan {

/// An experiment config (JSON, pipelines/configs/*.json): the dataset, the loop's options and
/// the seeds. Keys (all optional but "dataset"): dataset, dataset_dir, strategy,
/// attributes_per_query, num_batches, trials_per_batch, num_test_trials, budget_seconds,
/// max_steps, max_trial_seconds, discount, failure_probability, report_reward, alpha, beta,
/// delta, costs {behavior: seconds} (default: <dataset_dir>/costs.csv), seeds [..],
/// solver {target_gap, max_iterations, max_seconds}, learn {nested_fusion_weights, num_folds,
/// svm_c}, keep_test_trials.
struct ExperimentConfig {
  std::string dataset;
  std::filesystem::path dataset_dir;
  std::vector<std::uint64_t> seeds{1};
  LoopOptions loop;
  nlohmann::json json;  // the effective config, as recorded in every output
};

/// Applies `key=value` overrides (dotted keys for nested objects, value parsed as JSON or else
/// taken as a string) to `json`. @throws std::invalid_argument on a malformed override.
void ApplyOverrides(nlohmann::json* json, const std::vector<std::string>& overrides);

/// Parses a config; relative dataset_dir is kept as is. Costs default to
/// <dataset_dir>/costs.csv when the config has none. @throws onral::InputError naming
/// `name` and the key on unknown keys or wrong types.
ExperimentConfig ParseExperimentConfig(const nlohmann::json& json, const std::string& name);

}  // namespace onral::plan
