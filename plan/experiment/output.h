#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plan/experiment/loop.h"

namespace onral::plan {

/// The provenance every output carries: {"tool", "code_version", "seed", "config"}.
nlohmann::json Provenance(const nlohmann::json& config, std::uint64_t seed);

/// curve.csv: a '#' provenance line, then
/// batch,training_cost_hours,test_accuracy,mean_test_cost_seconds.
std::string FormatCurveCsv(const LoopResult& result, const nlohmann::json& provenance);
/// attribute_accuracy.csv: '#' provenance line, then batch,training_cost_hours,attribute,accuracy.
std::string FormatAttributeCsv(const LoopResult& result, const nlohmann::json& provenance);
/// observation_check.csv: '#' provenance line, then per batch and (attribute, behavior) the
/// planner's Theta (smoothed counts, accuracy P(z = y), kappa, n_labeled) beside the test
/// trials' confusion counts and accuracy:
/// batch,attribute,behavior,theta_tp,theta_fp,theta_fn,theta_tn,theta_accuracy,theta_kappa,
/// n_labeled,test_tp,test_fp,test_fn,test_tn,test_accuracy (empty when no test observation).
std::string FormatObservationCheckCsv(const LoopResult& result, const nlohmann::json& provenance);
/// calibration.csv: '#' provenance line, then per batch the bins of the test trials' belief in
/// their reported answer (CurvePoint::calibration): batch,bin,mean_belief,accuracy,count.
std::string FormatCalibrationCsv(const LoopResult& result, const nlohmann::json& provenance);
/// trials.jsonl: a {"provenance": ...} line, then one JSON object per trial.
std::string FormatTrialsJsonl(const LoopResult& result, const nlohmann::json& provenance);
/// The bad news of a run, one readable line each (no prefix): solves that stopped before the
/// target gap (how many, in how many batches, the mean bounds there), and a final test
/// accuracy at or below the majority-class rate. Empty when there is none.
std::vector<std::string> RunWarnings(const LoopResult& result);

/// run.json: provenance, object split, pretraining cost, RunWarnings(), timings per batch
/// (not deterministic: wall times).
std::string FormatRunJson(const LoopResult& result, const nlohmann::json& provenance);

}  // namespace onral::plan
