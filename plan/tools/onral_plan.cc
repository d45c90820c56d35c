// onral-plan: build an On-RAL query's POMDP, solve any Cassandra .pomdp file, simulate trials.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "common/atomic_file.h"
#include "common/format.h"
#include "common/tool.h"
#include "learn/observation_model.h"
#include "plan/alpha_vectors.h"
#include "plan/cassandra_format.h"
#include "plan/onral_model.h"
#include "plan/simulator.h"
#include "plan/solver.h"

namespace {

using namespace onral;
using namespace onral::plan;

// Flag limits: the time limit stays far inside the solver's clock (nanoseconds in 64 bits);
// the first trial's trace holds a belief per step, and every trial its returns.
constexpr double kMaxSeconds = 1e8;
constexpr int kMaxTrials = 10'000'000;
constexpr int kMaxSteps = 1'000'000;

std::string Join(const std::vector<std::string>& parts, const std::string& separator) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? separator : "") + parts[i];
  return out;
}

// A numeric flag: finite and within [low, high]; `low_open` excludes low itself.
void RequireRange(const char* flag, double value, double low, bool low_open, double high) {
  const bool ok = std::isfinite(value) && (low_open ? value > low : value >= low) && value <= high;
  if (!ok) {
    throw UsageError(std::string(flag) + ": " + FormatDouble(value) + " is not in " +
                     (low_open ? "(" : "[") + FormatDouble(low) + ", " + FormatDouble(high) + "]");
  }
}

// A list flag: names non-empty and each once.
void RequireDistinct(const char* flag, const std::vector<std::string>& names) {
  std::set<std::string> seen;
  for (const std::string& name : names) {
    if (name.empty()) throw UsageError(std::string(flag) + ": empty name");
    if (!seen.insert(name).second)
      throw UsageError(std::string(flag) + ": '" + name + "' given twice");
  }
}

// A file the user named for writing: its folder must exist (nothing is created for it) and it
// must not be a folder. Checked before any work is done.
void CheckOutputFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (fs::is_directory(path, error)) throw std::runtime_error(path + ": is a directory");
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, error))
    throw std::runtime_error(path + ": directory does not exist");
  CheckWritableFolder(parent.empty() ? fs::path(".") : parent, path + ": its folder");
}

// Whether two paths name one file (existing or not), after resolving '.', '..' and links.
bool SameFile(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  std::error_code error_a, error_b;
  const auto canonical_a = std::filesystem::weakly_canonical(a, error_a);
  const auto canonical_b = std::filesystem::weakly_canonical(b, error_b);
  return !error_a && !error_b && canonical_a == canonical_b;
}

// Reads a model, printing the parser's warnings (rows renormalised within a tolerance).
Pomdp ReadModel(const std::string& path) {
  std::vector<std::string> warnings;
  Pomdp pomdp = ReadPomdpFile(path, &warnings);
  for (const std::string& warning : warnings)
    std::fprintf(stderr, "onral-plan: warning: %s\n", warning.c_str());
  return pomdp;
}

// Bounds on stderr: redrawn on a terminal, one plain line a second otherwise.
SolverCallback ProgressPrinter() {
  const bool terminal = StderrIsTerminal();
  auto last = std::make_shared<double>(-1.0);
  return [terminal, last](const SolverProgress& p) {
    if (p.seconds - *last < (terminal ? 0.1 : 1.0)) return;
    *last = p.seconds;
    std::fprintf(stderr,
                 "%sonral-plan: iteration %ld  lower %.6g  upper %.6g  gap %.3g  vectors %d  "
                 "points %d  %.1fs%s",
                 terminal ? "\r" : "", p.iteration, p.lower_bound, p.upper_bound, p.gap,
                 p.num_vectors, p.num_belief_points, p.seconds, terminal ? "   " : "\n");
  };
}

SolverResult SolveAndReport(const Pomdp& pomdp, const SolverOptions& options) {
  SolverResult result = SolvePomdp(pomdp, options, ProgressPrinter());
  if (StderrIsTerminal()) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "onral-plan: %s (%d groups of states)\n", result.message.c_str(),
               result.num_groups);
  return result;
}

// Which attributes each relaxation keeps, by their position in the state names x<k>_<bits>
// (1 = the first queried attribute): "1", "2", "1+2". A bit is kept when flipping it in some
// model state changes the relaxation state it maps to.
std::string RelaxationNames(const Pomdp& pomdp,
                            const std::vector<AttributeRelaxation>& relaxations) {
  std::map<std::string, int> index;
  for (int s = 0; s < pomdp.num_states(); ++s) index[pomdp.state_name(s)] = s;
  std::vector<std::string> names;
  for (const AttributeRelaxation& relaxation : relaxations) {
    std::set<std::size_t> kept;
    for (int s = 0; s < pomdp.num_states(); ++s) {
      const std::string& name = pomdp.state_name(s);
      const auto bar = name.find('_');
      if (bar == std::string::npos) continue;
      for (std::size_t j = bar + 1; j < name.size(); ++j) {
        std::string flipped = name;
        flipped[j] = flipped[j] == '0' ? '1' : '0';
        const auto other = index.find(flipped);
        if (other != index.end() && relaxation.state_map[s] != relaxation.state_map[other->second])
          kept.insert(j - bar);
      }
    }
    std::string text;
    for (std::size_t bit : kept) text += (text.empty() ? "" : "+") + std::to_string(bit);
    names.push_back(text.empty() ? "?" : text);
  }
  return Join(names, " ");
}

std::string BeliefText(const Pomdp& pomdp, const std::vector<double>& belief) {
  std::vector<int> order;
  for (int s = 0; s < pomdp.num_states(); ++s) {
    if (belief[s] > 0) order.push_back(s);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return belief[a] > belief[b]; });
  std::ostringstream out;
  for (std::size_t i = 0; i < order.size() && i < 8; ++i) {
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%s%s:%.3f", i ? " " : "",
                  pomdp.state_name(order[i]).c_str(), belief[order[i]]);
    out << buffer;
  }
  if (order.size() > 8) out << " ...";
  return out.str();
}

// build: a query's On-RAL POMDP from a dataset folder (or named files) to a .pomdp file.
struct BuildCommand {
  std::string theta_path, dataset, dataset_dir, costs_path, out_path,
      out_dir = EnvOr("OUT_DIR", "out");
  std::vector<std::string> attributes, behaviors;
  OnralModelOptions model_options;

  CLI::App* Add(CLI::App& app) {
    auto* build =
        app.add_subcommand("build", "build a query's On-RAL POMDP as a Cassandra .pomdp file");
    build->add_option("--observation-model", theta_path,
                      "observation_model.csv (default OUT_DIR/<dataset>/observation_model.csv)");
    build->add_option("--attributes", attributes, "queried attributes, in order")
        ->required()
        ->delimiter(',');
    build->add_option("--behaviors", behaviors, "behaviors to use (default: all with a known role)")
        ->delimiter(',');
    build->add_option("--dataset-dir", dataset_dir,
                      "a dataset folder (as onral-learn's): observation_model.csv and costs.csv "
                      "from there, output "
                      "to DIR/pomdp/<a1+a2>.pomdp");
    build->add_option(
        "--dataset", dataset,
        "dataset name: the same as --dataset-dir OUT_DIR/<dataset>; without a costs.csv there only "
        "cy101 has built-in costs");
    build->add_option("--costs", costs_path,
                      "behavior costs in seconds: costs.csv (behavior,cost), or action_costs.txt "
                      "(behavior cost, or "
                      "behavior,cost_a,cost_b) (default: the dataset folder's costs.csv)");
    build->add_option("--discount", model_options.discount, "discount factor in (0, 1]")
        ->capture_default_str();
    // Defaults are ItrsOptions' (plan/itrs_reward.h); the experiment configs set their own.
    build
        ->add_option("--alpha", model_options.itrs.alpha,
                     "ITRS entropy weight in [0, 1e6]; alpha = beta = 0: no shaping (Repeated "
                     "Assembly); the "
                     "experiment configs set their own (docs/plan.md)")
        ->capture_default_str();
    build
        ->add_option("--beta", model_options.itrs.beta,
                     "ITRS information-extent weight in [0, 1e6]")
        ->capture_default_str();
    build
        ->add_option("--delta", model_options.itrs.delta,
                     "ITRS bound on labeled counts, in [1, 1e15]")
        ->capture_default_str();
    build->add_option("--out-dir", out_dir,
                      "the folder of --dataset's folders (default OUT_DIR or out)");
    build->add_option("--output", out_path,
                      "the .pomdp file (default OUT_DIR/<dataset>/pomdp/<a1+a2>.pomdp)");
    return build;
  }

  // --attributes and --behaviors against the observation model they will be read from.
  void CheckNamesIn(const learn::ObservationModel& theta, const std::string& path) const {
    const auto known = theta.Attributes();
    for (const auto& a : attributes) {
      if (std::find(known.begin(), known.end(), a) == known.end())
        throw UsageError("--attributes: '" + a + "' is not in " + path + " (it has " +
                         Join(known, ", ") + ")");
    }
    const auto present = theta.Behaviors();
    for (const auto& b : behaviors) {
      if (!IsKnownRole(BehaviorRole(b)))
        throw UsageError("--behaviors: '" + b +
                         "' has no known role (look, push, tap, poke, press, grasp, lift, hold, "
                         "shake, lower, drop)");
      if (std::find(present.begin(), present.end(), b) == present.end())
        throw UsageError("--behaviors: '" + b + "' is not in " + path);
    }
  }

  int Run() {
    // Flags first (usage errors, exit 2), then the files they name.
    RequireDistinct("--attributes", attributes);
    if (attributes.size() > 10) throw UsageError("--attributes: at most 10 attributes");
    RequireDistinct("--behaviors", behaviors);
    RequireRange("--discount", model_options.discount, 0, true, 1);
    RequireRange("--alpha", model_options.itrs.alpha, 0, false, kMaxItrsWeight);
    RequireRange("--beta", model_options.itrs.beta, 0, false, kMaxItrsWeight);
    // delta bounds labeled counts (whole numbers): below 1 it only inflates IE, and the rewards.
    RequireRange("--delta", model_options.itrs.delta, 1, false, 1e15);
    if (!dataset.empty() && !dataset_dir.empty())
      throw UsageError("--dataset and --dataset-dir: give one of them");
    if (!dataset.empty()) dataset_dir = out_dir + "/" + dataset;
    if (dataset_dir.empty()) {
      if (costs_path.empty()) throw UsageError("--costs or --dataset-dir is required");
      if (theta_path.empty()) throw UsageError("--observation-model or --dataset-dir is required");
      if (out_path.empty()) throw UsageError("--output or --dataset-dir is required");
    } else if (theta_path.empty() && !std::filesystem::is_directory(dataset_dir)) {
      throw UsageError((dataset.empty() ? "--dataset-dir " : "--dataset " + dataset + ": ") +
                       dataset_dir + ": no such folder");
    }
    // Costs: --costs, else the dataset folder's costs.csv, else (cy101 only) the built-in ones.
    bool builtin_costs = false;
    if (costs_path.empty()) {
      const std::string folder_costs = dataset_dir + "/costs.csv";
      if (std::filesystem::exists(folder_costs)) {
        costs_path = folder_costs;
      } else if (dataset == "cy101") {
        builtin_costs = true;
      } else {
        throw UsageError(folder_costs +
                         ": no such file; write the robot's behavior costs there (behavior,cost in "
                         "seconds, as pipelines/synth_costs.csv) or give --costs");
      }
    }
    if (theta_path.empty()) theta_path = dataset_dir + "/observation_model.csv";
    if (!out_path.empty()) CheckOutputFile(out_path);
    CheckInputFile(theta_path);
    auto theta = learn::ReadObservationModel(theta_path);
    model_options.costs = builtin_costs ? Cy101Costs() : ReadActionCosts(costs_path);
    std::fprintf(stderr, "onral-plan: observation model %s, costs %s\n", theta_path.c_str(),
                 builtin_costs ? "built in (cy101)" : costs_path.c_str());
    CheckNamesIn(theta, theta_path);
    model_options.attributes = attributes;
    model_options.behaviors = behaviors;
    Pomdp pomdp = BuildOnralModel(theta, model_options);
    if (out_path.empty()) out_path = dataset_dir + "/pomdp/" + Join(attributes, "+") + ".pomdp";
    WritePomdpFile(out_path, pomdp);
    std::fprintf(stderr, "onral-plan: wrote %s (%d states, %d actions, %d observations)\n",
                 out_path.c_str(), pomdp.num_states(), pomdp.num_actions(),
                 pomdp.num_observations());
    return 0;
  }
};

// solve: any Cassandra file; the policy to .alpha (and SARSOP's .policy).
struct SolveCommand {
  std::string model_path, policy_path, sarsop_path;
  SolverOptions solver_options;
  bool single_group = false, no_relaxations = false;
  int relaxation_bits = 3;

  CLI::App* Add(CLI::App& app) {
    auto* solve = app.add_subcommand(
        "solve",
        "solve a Cassandra .pomdp file; last stdout line: lower= upper= gap= vectors= seconds=");
    // A person at a terminal gets a minute, not the library's 10 s.
    solver_options.max_seconds = 60;
    solve->add_option("model", model_path, "the .pomdp file")->required();
    solve->add_option("--gap", solver_options.target_gap, "target gap relative to |V(b0)|, >= 0")
        ->capture_default_str();
    solve
        ->add_option("--time-limit", solver_options.max_seconds,
                     "seconds, in (0, 1e8]; a minute for a person at a terminal (the library's "
                     "default is 10 s; "
                     "the experiment configs bound solves by iterations)")
        ->capture_default_str();
    solve
        ->add_option("--threads", solver_options.threads,
                     "threads for the relaxations and the policy graph (0: one per core)")
        ->capture_default_str()
        ->check(CLI::Range(0, 256));
    solve->add_option("--policy", policy_path, "write the alpha vectors here (.alpha)");
    solve->add_option("--sarsop-policy", sarsop_path, "also write SARSOP .policy XML here");
    solve->add_flag("--single-group", single_group,
                    "do not split off the fully observable part of the state");
    solve->add_flag("--no-relaxations", no_relaxations,
                    "do not bound On-RAL-named models by their relaxations (attributes, pairs, "
                    "triples) and own grid (N <= 4)");
    solve
        ->add_option("--relaxation-bits", relaxation_bits,
                     "largest attribute subset bounded by a grid (4: also quadruples at N=5, each "
                     "a large 4-D grid)")
        ->capture_default_str()
        ->check(CLI::Range(1, 4));
    return solve;
  }

  int Run() {
    RequireRange("--gap", solver_options.target_gap, 0, false, 1e300);
    RequireRange("--time-limit", solver_options.max_seconds, 0, true, kMaxSeconds);
    if (!policy_path.empty()) CheckOutputFile(policy_path);
    if (!sarsop_path.empty()) CheckOutputFile(sarsop_path);
    // Writing a policy over the model (or both policies to one file) would lose a file.
    for (const auto& [flag, path] :
         {std::pair{"--policy", policy_path}, std::pair{"--sarsop-policy", sarsop_path}}) {
      if (!path.empty() && SameFile(path, model_path))
        throw UsageError(std::string(flag) + ": " + path + " is the model");
    }
    if (!policy_path.empty() && SameFile(policy_path, sarsop_path)) {
      throw UsageError("--policy and --sarsop-policy name the same file " + policy_path);
    }
    solver_options.exploit_observable = !single_group;
    Pomdp pomdp = ReadModel(model_path);
    if (!no_relaxations) solver_options.relaxations = RelaxationsFromNames(pomdp, relaxation_bits);
    SolverResult result = SolveAndReport(pomdp, solver_options);
    if (!solver_options.relaxations.empty()) {
      std::fprintf(stderr,
                   "onral-plan: upper bounds from relaxations onto attribute subsets (positions in "
                   "the state names "
                   "x<k>_<bits>): %s; %d of %zu passed the solver's checks and were used\n",
                   RelaxationNames(pomdp, solver_options.relaxations).c_str(),
                   result.num_relaxations_used, solver_options.relaxations.size());
    }
    if (result.controller_vectors > 0) {
      std::fprintf(stderr, "onral-plan: controller lower bound: %ld vectors\n",
                   result.controller_vectors);
    }
    if (!policy_path.empty()) WriteAlphaFile(policy_path, result.policy);
    if (!sarsop_path.empty()) WriteSarsopPolicy(sarsop_path, result.policy, model_path);
    std::printf("termination=%s iterations=%ld groups=%d\n",
                TerminationName(result.termination).c_str(), result.iterations, result.num_groups);
    std::printf("lower=%s upper=%s gap=%s vectors=%d seconds=%.3f\n",
                FormatDouble(result.lower_bound).c_str(), FormatDouble(result.upper_bound).c_str(),
                FormatDouble(result.gap).c_str(), result.num_vectors, result.seconds);
    return 0;
  }
};

// simulate: trials of a policy (read, or solved first), the first trial's trace.
struct SimulateCommand {
  std::string model_path, policy_path;
  SimulationOptions sim_options;
  SolverOptions solver_options;

  CLI::App* Add(CLI::App& app) {
    auto* simulate = app.add_subcommand(
        "simulate", "simulate trials of a policy and print the first trial's trace");
    // Solving is only a convenience here (no policy given): the library's 10 s.
    solver_options.max_seconds = 10;
    simulate->add_option("model", model_path, "the .pomdp file")->required();
    simulate->add_option("--policy", policy_path, "an .alpha file (default: solve first)");
    simulate->add_option("--trials", sim_options.num_trials, "number of trials")
        ->capture_default_str()
        ->check(CLI::Range(1, kMaxTrials));
    simulate->add_option("--seed", sim_options.seed, "random seed, >= 0")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    simulate->add_option("--max-steps", sim_options.max_steps, "steps per trial")
        ->capture_default_str()
        ->check(CLI::Range(1, kMaxSteps));
    simulate
        ->add_option("--gap", solver_options.target_gap, "when solving: target relative gap, >= 0")
        ->capture_default_str();
    simulate
        ->add_option(
            "--time-limit", solver_options.max_seconds,
            "when solving: seconds, in (0, 1e8] (the library's default; solve gives a minute)")
        ->capture_default_str();
    simulate
        ->add_option("--threads", solver_options.threads, "when solving: threads (0: one per core)")
        ->capture_default_str()
        ->check(CLI::Range(0, 256));
    return simulate;
  }

  int Run() {
    RequireRange("--gap", solver_options.target_gap, 0, false, 1e300);
    RequireRange("--time-limit", solver_options.max_seconds, 0, true, kMaxSeconds);
    if (!policy_path.empty()) CheckInputFile(policy_path);
    Pomdp pomdp = ReadModel(model_path);
    AlphaVectors policy;
    double lower = 0, upper = 0;
    const bool solved = policy_path.empty();
    if (solved) {
      solver_options.relaxations = RelaxationsFromNames(pomdp);
      SolverResult result = SolveAndReport(pomdp, solver_options);
      policy = std::move(result.policy);
      lower = result.lower_bound;
      upper = result.upper_bound;
    } else {
      policy = ReadAlphaFile(policy_path, pomdp.num_states(), pomdp.num_actions());
    }
    SimulationResult sim = Simulate(pomdp, policy, sim_options);
    // The belief is the one the action was chosen from (before its observation).
    std::printf("step\taction\tobservation\treward\tbelief_before_action\n");
    for (const TraceStep& step : sim.trials[0].steps) {
      std::printf("%d\t%s\t%s\t%s\t%s\n", step.step, pomdp.action_name(step.action).c_str(),
                  pomdp.observation_name(step.observation).c_str(),
                  FormatDouble(step.reward).c_str(), BeliefText(pomdp, step.belief).c_str());
    }
    std::printf(
        "trials=%d mean_discounted_return=%s standard_error=%s expected_return=%s "
        "expected_standard_error=%s "
        "at_step_limit=%d",
        sim_options.num_trials, FormatDouble(sim.mean_discounted_return).c_str(),
        FormatDouble(sim.standard_error).c_str(), FormatDouble(sim.mean_expected_return).c_str(),
        FormatDouble(sim.expected_standard_error).c_str(), sim.trials_at_step_limit);
    if (solved)
      std::printf(" lower=%s upper=%s", FormatDouble(lower).c_str(), FormatDouble(upper).c_str());
    std::printf("\n");
    return 0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  return RunTool("onral-plan", [&] {
    CLI::App app{
        "onral-plan: On-RAL POMDPs (build), an anytime point-based solver (solve), trials "
        "(simulate)"};
    app.require_subcommand(1);
    BuildCommand build;
    SolveCommand solve;
    SimulateCommand simulate;
    CLI::App* build_app = build.Add(app);
    CLI::App* solve_app = solve.Add(app);
    simulate.Add(app);
    ParseCommandLine(app, argc, argv);
    if (build_app->parsed()) return build.Run();
    if (solve_app->parsed()) return solve.Run();
    return simulate.Run();
  });
}
