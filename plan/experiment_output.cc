#include "plan/experiment_output.h"

#include <cmath>
#include <sstream>

#include "common/atomic_file.h"
#include "common/version.h"

namespace onral::plan {

nlohmann::json Provenance(const nlohmann::json& config, std::uint64_t seed) {
  return {{"tool", "onral-experiment"}, {"code_version", CodeVersion()}, {"seed", seed}, {"config", config}};
}

std::string FormatCurveCsv(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << "# " << provenance.dump() << '\n';
  out << "batch,training_cost_hours,test_accuracy,mean_test_cost_seconds\n";
  for (const auto& p : result.curve) {
    out << p.batch << ',' << FormatDouble(p.training_cost_hours) << ',' << FormatDouble(p.test_accuracy) << ','
        << FormatDouble(p.mean_test_cost) << '\n';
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
      out << p.batch << ',' << FormatDouble(p.training_cost_hours) << ',' << result.attributes[a] << ','
          << FormatDouble(p.attribute_accuracy[a]) << '\n';
    }
  }
  return out.str();
}

std::string FormatObservationCheckCsv(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << "# " << provenance.dump() << '\n';
  out << "batch,attribute,behavior,theta_tp,theta_fp,theta_fn,theta_tn,theta_accuracy,theta_kappa,n_labeled,"
         "test_tp,test_fp,test_fn,test_tn,test_accuracy\n";
  for (const auto& p : result.curve) {
    for (const auto& c : p.observation_checks) {
      const auto& e = c.theta;
      const int tests = c.test_tp + c.test_fp + c.test_fn + c.test_tn;
      out << p.batch << ',' << e.attribute << ',' << e.behavior << ',' << FormatDouble(e.tp) << ','
          << FormatDouble(e.fp) << ',' << FormatDouble(e.fn) << ',' << FormatDouble(e.tn) << ','
          << FormatDouble((e.tp + e.tn) / (e.tp + e.fp + e.fn + e.tn)) << ',' << FormatDouble(e.kappa) << ','
          << e.n_labeled << ',' << c.test_tp << ',' << c.test_fp << ',' << c.test_fn << ',' << c.test_tn << ','
          << (tests > 0 ? FormatDouble(static_cast<double>(c.test_tp + c.test_tn) / tests) : "") << '\n';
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
      out << p.batch << ',' << b.bin << ',' << FormatDouble(b.mean_belief) << ',' << FormatDouble(b.accuracy) << ','
          << b.count << '\n';
    }
  }
  return out.str();
}

std::string FormatTrialsJsonl(const LoopResult& result, const nlohmann::json& provenance) {
  std::ostringstream out;
  out << nlohmann::json{{"provenance", provenance}}.dump() << '\n';
  for (const auto& t : result.trials) {
    nlohmann::json j = {{"phase", t.phase},     {"batch", t.batch},       {"index", t.index},
                        {"object", t.object},   {"query", t.query},       {"truth", t.truth},
                        {"actions", t.actions}, {"observations", t.observations},
                        {"recorded_trials", t.recorded_trials},           {"beliefs", t.beliefs},
                        {"answer", t.answer},   {"correct", t.correct},   {"forced", t.forced},
                        {"cost", t.cost}};
    out << j.dump() << '\n';
  }
  return out.str();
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
                       {"delta", p.delta},
                       {"reliability", p.reliability},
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
                      {"simulated_steps", result.num_simulated_steps},
                      {"final_instances", result.final_instances},
                      {"batches", batches}};
  return j.dump(1) + "\n";
}

}  // namespace onral::plan
