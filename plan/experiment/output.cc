#include "plan/experiment/output.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/atomic_file.h"
#include "common/format.h"
#include "common/version.h"

namespace onral::plan {

nlohmann::json Provenance(const nlohmann::json& config, std::uint64_t seed) {
  return {{"tool", "onral-experiment"},
          {"code_version", CodeVersion()},
          {"seed", seed},
          {"config", config}};
}

std::string FormatCurveCsv(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << "# " << provenance.dump() << '\n';
  out << "batch,training_cost_hours,test_accuracy,mean_test_cost_seconds\n";
  for (const auto& p : result.curve) {
    out << p.batch << ',' << FormatDouble(p.training_cost_hours) << ','
        << FormatDouble(p.test_accuracy) << ',' << FormatDouble(p.mean_test_cost) << '\n';
  }
  return out.str();
}

std::string FormatAttributeCsv(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << "# " << provenance.dump() << '\n';
  out << "batch,training_cost_hours,attribute,accuracy\n";
  for (const auto& p : result.curve) {
    for (std::size_t a = 0; a < result.attributes.size() && a < p.attribute_accuracy.size(); ++a) {
      if (std::isnan(p.attribute_accuracy[a])) continue;
      out << p.batch << ',' << FormatDouble(p.training_cost_hours) << ',' << result.attributes[a]
          << ',' << FormatDouble(p.attribute_accuracy[a]) << '\n';
    }
  }
  return out.str();
}

std::string FormatObservationCheckCsv(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << "# " << provenance.dump() << '\n';
  out << "batch,attribute,behavior,theta_tp,theta_fp,theta_fn,theta_tn,theta_accuracy,theta_kappa,"
         "n_labeled,"
         "test_tp,test_fp,test_fn,test_tn,test_accuracy\n";
  for (const auto& p : result.curve) {
    for (const auto& c : p.observation_checks) {
      const auto& e = c.theta;
      const int tests = c.test_tp + c.test_fp + c.test_fn + c.test_tn;
      out << p.batch << ',' << e.attribute << ',' << e.behavior << ',' << FormatDouble(e.tp) << ','
          << FormatDouble(e.fp) << ',' << FormatDouble(e.fn) << ',' << FormatDouble(e.tn) << ','
          << FormatDouble((e.tp + e.tn) / (e.tp + e.fp + e.fn + e.tn)) << ','
          << FormatDouble(e.kappa) << ',' << e.n_labeled << ',' << c.test_tp << ',' << c.test_fp
          << ',' << c.test_fn << ',' << c.test_tn << ','
          << (tests > 0 ? FormatDouble(static_cast<double>(c.test_tp + c.test_tn) / tests) : "")
          << '\n';
    }
  }
  return out.str();
}

std::string FormatCalibrationCsv(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << "# " << provenance.dump() << '\n';
  out << "batch,bin,mean_belief,accuracy,count\n";
  for (const auto& p : result.curve) {
    for (const auto& b : p.calibration) {
      out << p.batch << ',' << b.bin << ',' << FormatDouble(b.mean_belief) << ','
          << FormatDouble(b.accuracy) << ',' << b.count << '\n';
    }
  }
  return out.str();
}

std::string FormatTrialsJsonl(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << nlohmann::json{{"provenance", provenance}}.dump() << '\n';
  for (const auto& t : result.trials) {
    nlohmann::json j = {{"phase", t.phase},
                        {"batch", t.batch},
                        {"index", t.index},
                        {"object", t.object},
                        {"query", t.query},
                        {"truth", t.truth},
                        {"actions", t.actions},
                        {"observations", t.observations},
                        {"recorded_trials", t.recorded_trials},
                        {"beliefs", t.beliefs},
                        {"answer", t.answer},
                        {"correct", t.correct},
                        {"forced", t.forced},
                        {"cost", t.cost}};
    out << j.dump() << '\n';
  }
  return out.str();
}

namespace {
// Four significant digits: enough to read a warning.
std::string Short(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}
}  // namespace

std::vector<std::string> RunWarnings(const LoopResult& result) {
  std::vector<std::string> warnings;
  int solves = 0, unconverged = 0, batches = 0;
  double lower = 0, upper = 0;  // mean bounds over the batches with an unconverged solve
  for (const auto& p : result.curve) {
    solves += p.num_solves;
    unconverged += p.num_unconverged;
    if (p.num_unconverged == 0) continue;
    ++batches;
    lower += p.mean_lower_bound;
    upper += p.mean_upper_bound;
  }
  if (unconverged > 0) {
    std::ostringstream line;
    line << unconverged << " of " << solves
         << " solves stopped at the solver's iteration or time limit before its "
         << "target gap, in " << batches << " of " << result.curve.size()
         << " batches (mean bounds on V(b0) there: "
         << "lower " << Short(lower / batches) << ", upper " << Short(upper / batches)
         << "); the policies may be far from optimal (config: solver.max_iterations, "
            "solver.max_seconds)";
    warnings.push_back(line.str());
  }
  // At or below always answering the most frequent value: the planner added nothing.
  if (!result.curve.empty() && result.curve.back().test_accuracy <= result.majority_rate) {
    int below = 0;
    for (const auto& p : result.curve) below += p.test_accuracy <= result.majority_rate;
    std::ostringstream line;
    line << "final test accuracy " << Short(result.curve.back().test_accuracy)
         << " is not above the majority-class rate " << Short(result.majority_rate)
         << " (always answering each attribute's most frequent value); " << below << " of "
         << result.curve.size() << " batches at or below it";
    warnings.push_back(line.str());
  }
  return warnings;
}

std::string FormatRunJson(const LoopResult& result, const nlohmann::json& provenance) {
  nlohmann::json batches = nlohmann::json::array();
  for (const auto& p : result.curve) {
    batches.push_back({{"batch", p.batch},
                       {"training_cost_hours", p.training_cost_hours},
                       {"test_accuracy", p.test_accuracy},
                       {"num_solves", p.num_solves},
                       {"mean_lower_bound", p.mean_lower_bound},
                       {"mean_upper_bound", p.mean_upper_bound},
                       {"num_unconverged", p.num_unconverged},
                       {"calibration_error", p.calibration_error},
                       {"mean_answer_belief", p.mean_answer_belief},
                       {"mean_positive_reward_steps", p.mean_positive_reward_steps},
                       {"base_rate_accuracy", p.base_rate_accuracy},
                       {"delta", p.delta},
                       {"reliability", p.reliability},
                       {"reliability_trials", p.reliability_trials},
                       {"learn_seconds", p.learn_seconds},
                       {"solve_seconds", p.solve_seconds},
                       {"trial_seconds", p.trial_seconds}});
  }
  nlohmann::json j = {{"provenance", provenance},
                      {"attributes", result.attributes},
                      {"behaviors", result.behaviors},
                      {"pretraining_objects", result.pretraining_objects},
                      {"training_objects", result.training_objects},
                      {"testing_objects", result.testing_objects},
                      {"pretraining_cost_hours", result.pretraining_cost_hours},
                      {"majority_rate", result.majority_rate},
                      {"warnings", RunWarnings(result)},
                      {"simulated_steps", result.num_simulated_steps},
                      {"final_instances", result.final_instances},
                      {"batches", batches}};
  return j.dump(1) + "\n";
}

}  // namespace onral::plan
