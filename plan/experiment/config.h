#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/csv.h"
#include "learn/dataset.h"
#include "plan/experiment/loop.h"

namespace onral::plan {

/// A config error. `from_command_line`: the bad value came from a flag (--set, --seed,
/// --dataset-dir), so the tool reports it as a usage error.
class ConfigError : public InputError {
 public:
  ConfigError(const std::string& message, bool from_command_line)
      : InputError(message), from_command_line(from_command_line) {}
  bool from_command_line = false;
};

/// An experiment config (JSON, pipelines/configs/*.json): the dataset, the loop's options and
/// the seeds. Keys (all optional but "dataset"), with their accepted values:
///   dataset (non-empty string), dataset_dir (string), strategy (itrs, itrs-calibrated,
///   random-legal, random-legal-offline, repeated-assembly), attributes_per_query (1..4),
///   num_batches (0..10000), trials_per_batch (0..1000000, 0: 40 for N = 1, 50 for N = 2),
///   num_test_trials (0..10000000), budget_seconds (>= 0), max_steps (1..1000000),
///   max_trial_seconds (>= 0), discount (0 < d < 1), failure_probability (0 <= p < 1),
///   report_reward (> 0), alpha, beta (>= 0), delta (> 0, or "auto": LoopOptions::auto_delta),
///   bounded_shaping (bool), pretraining ("all-attributes" or "query"), evaluate_on ("test"
///   or "validation"), costs {behavior: seconds > 0} (default: <dataset_dir>/costs.csv),
///   seeds [integers 0..2^64-1, at least one; onral-experiment runs one run: one seed, or --seed],
///   solver {target_gap (>= 0), max_iterations (>= 0), max_seconds (> 0)},
///   learn {nested_fusion_weights (bool), num_folds (2..1000), svm_c (> 0)},
///   calibrated {base_rate_prior, shrink_theta, fit_reliability, fit_on_unseen_objects (bools)},
///   keep_test_trials, merge_repeated_recordings (bools), comment (anything).
/// Numbers must be finite; integers must be whole numbers.
struct ExperimentConfig {
  std::string name;  // the config file, as errors name it
  std::string dataset;
  std::filesystem::path dataset_dir;
  std::vector<std::uint64_t> seeds{1};
  LoopOptions loop;
  nlohmann::json json;               // the effective config, as recorded in every output
  std::filesystem::path costs_file;  // <dataset_dir>/costs.csv when the config has no costs
  /// Where each key given on the command line came from (dotted key -> "--set k=v"), so
  /// errors name the flag rather than the file.
  std::map<std::string, std::string> origins;
};

/// Parses JSON config text. @throws InputError naming `name` on invalid JSON (with line and
/// column) and on a key given twice in one object (nlohmann keeps the last silently).
nlohmann::json ParseConfigJson(const std::string& text, const std::string& name);

/// Reads and parses a config file: "<path>: no such file", "<path>: is a directory", then
/// as ParseConfigJson().
nlohmann::json ReadConfigFile(const std::filesystem::path& path);

/// Applies `key=value` overrides (dotted keys for nested objects, value parsed as JSON or else
/// taken as a string) to `json`. @throws std::invalid_argument on a malformed override (no
/// '=', an empty key part, or a dotted key through a value that is not an object).
void ApplyOverrides(nlohmann::json* json, const std::vector<std::string>& overrides);

/// Parses and range-checks a config; relative dataset_dir is kept as is. Costs default to
/// <dataset_dir>/costs.csv when the config has none. `origins` maps the dotted keys given on
/// the command line to the flag that gave them (errors then name the flag). @throws
/// ConfigError naming `name` and the key (or the flag) on unknown keys, wrong types and
/// values out of range; InputError naming the file if the costs cannot be read.
ExperimentConfig ParseExperimentConfig(const nlohmann::json& json, const std::string& name,
                                       const std::map<std::string, std::string>& origins = {});

/// Fails unless dataset_dir is a folder, naming the key (or flag) it came from.
/// @throws ConfigError.
void CheckDatasetFolder(const ExperimentConfig& config);

/// Checks what RunOnralLoop() would reject only once it runs: every attribute in the
/// dataset, at least attributes_per_query of them, a cost (finite, > 0) for every behavior
/// with a known role, and at least 3 objects labeled for attributes_per_query attributes.
/// `attributes_path` names the attribute list in errors. @throws ConfigError naming the key
/// or the file.
void CheckExperimentInputs(const ExperimentConfig& config, const learn::Dataset& recorded,
                           const std::vector<std::string>& attributes,
                           const std::filesystem::path& attributes_path);

/// "<path>: no such file" / "<path>: is a directory" / "<path>: no such folder" /
/// "<path>: is not a folder", prefixed with `what` when not empty ("--config", a key).
/// @throws InputError.
void CheckInputFile(const std::filesystem::path& path, const std::string& what = "");
void CheckInputFolder(const std::filesystem::path& path, const std::string& what = "");

}  // namespace onral::plan
