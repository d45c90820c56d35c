#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "plan/onral_loop.h"

namespace onral::plan {

/// The provenance every output carries: {"tool", "code_version", "seed", "config"}.
nlohmann::json Provenance(const nlohmann::json& config, std::uint64_t seed);

/// curve.csv: a '#' provenance line, then
/// batch,training_cost_hours,test_accuracy,mean_test_cost_seconds.
std::string FormatCurveCsv(const LoopResult& result, const nlohmann::json& provenance);
/// attribute_accuracy.csv: '#' provenance line, then batch,training_cost_hours,attribute,accuracy.
std::string FormatAttributeCsv(const LoopResult& result, const nlohmann::json& provenance);
/// trials.jsonl: a {"provenance": ...} line, then one JSON object per trial.
std::string FormatTrialsJsonl(const LoopResult& result, const nlohmann::json& provenance);
/// run.json: provenance, object split, pretraining cost, timings per batch (not
/// deterministic: wall times).
std::string FormatRunJson(const LoopResult& result, const nlohmann::json& provenance);

}  // namespace onral::plan
