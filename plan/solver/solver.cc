#include "plan/solver.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/atomic_file.h"
#include "common/check.h"
#include "common/format.h"
#include "common/parallel.h"
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

// The solve: initial bounds, the relaxations' grids and the controller first, then trials
// until the gap, the time or the trial limit ends them, with policy graph passes and the
// large grids beside them; then the policy and the result.
SolverResult Solver::Run(const SolverCallback& callback) {
  if (options_.tuning.scan_cache_entries > 0)
    cache_ = ScanCache(static_cast<std::size_t>(options_.tuning.scan_cache_entries));
  InitLower();
  InitUpper();
  RunState run;
  run.callback = &callback;
  run.concurrent = ParallelThreads(2, options_.threads) >= 2;
  run.free_running = run.concurrent && options_.max_iterations == 0;
  PrepareRelaxations(&run);
  if (options_.tuning.controller_grid_points > 0) RunController(&run);
  phase_ = SolverPhase::kTrials;
  CountGroups(&run.result);
  run.lower = Lower(groups_[root_group_], root_belief_.data());
  run.upper = Upper(groups_[root_group_], root_belief_.data());
  run.next_graph = options_.tuning.policy_graph_iteration;
  while (true) {
    if (!run.late_grids.indices.empty() && run.late_grids.pass.done()) AttachLateGrids(&run);
    if (Ends(&run)) break;
    ++run.iteration;
    RunTrial(run.iteration, run.lower, run.upper);
    if (options_.tuning.policy_graph_iteration > 0) ScheduleGraphPass(&run);
    run.lower = std::max(run.lower, Lower(groups_[root_group_], root_belief_.data()));
    run.upper = std::min(run.upper, Upper(groups_[root_group_], root_belief_.data()));
    PruneUnused();
    Report(run);
  }
  if (run.graph) MergeLastGraphPass(&run);
  return Result(&run);
}

double Solver::Elapsed() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

SolverView Solver::View() {
  SolverView view;
  view.groups = &groups_;
  view.factored_dims = &factored_dims_;
  view.root_group = root_group_;
  view.root_belief = &root_belief_;
  view.gamma = gamma_;
  view.scale = scale_;
  view.options = &options_;
  view.late = [this](Clock::time_point deadline) { return Late(deadline); };
  return view;
}

// The controller's vectors join the groups' lower bounds, in the order it gives them.
void Solver::RunController(RunState* run) {
  phase_ = SolverPhase::kController;
  const std::vector<ControllerVector> vectors =
      ControllerBound(View()).Compute(std::min<Clock::time_point>(
          deadline_,
          Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                             options_.tuning.controller_seconds_fraction * options_.max_seconds))));
  for (const ControllerVector& v : vectors)
    groups_[v.group].lower.Append(v.values.data(), v.action);
  run->result.controller_vectors = static_cast<long>(vectors.size());
  graph_quantized_ = run->result.controller_vectors > 0;
}

void Solver::CountGroups(SolverResult* result) const {
  result->num_groups = static_cast<int>(groups_.size());
  for (const Group& g : groups_) {
    result->num_factored_groups += g.upper.factored() ? 1 : 0;
    result->num_decomposed_groups += g.decomposition.empty() && g.subsets.empty() ? 0 : 1;
  }
}

void Solver::CountVectorsAndPoints(int* vectors, int* points) const {
  *vectors = *points = 0;
  for (const Group& g : groups_) {
    *vectors += g.lower.count();
    *points += static_cast<int>(g.upper.num_points());
  }
}

bool Solver::Ends(RunState* run) {
  if (RelativeGap(run->lower, run->upper) <= options_.target_gap) {
    run->termination = Termination::kConverged;
    return true;
  }
  if (Elapsed() >= options_.max_seconds || StopRequested()) {
    run->termination = Termination::kTimeLimit;
    return true;
  }
  if (options_.max_iterations > 0 && run->iteration >= options_.max_iterations) {
    run->termination = Termination::kIterationLimit;
    return true;
  }
  return false;
}

void Solver::Report(const RunState& run) const {
  if (!*run.callback) return;
  SolverProgress progress;
  progress.iteration = run.iteration;
  progress.lower_bound = run.lower;
  progress.upper_bound = run.upper;
  progress.gap = RelativeGap(run.lower, run.upper);
  CountVectorsAndPoints(&progress.num_vectors, &progress.num_belief_points);
  progress.num_relaxations_used = run.result.num_relaxations_used;
  progress.seconds = Elapsed();
  (*run.callback)(progress);
}

// The policy over the full state space: entries outside a vector's group get a value below
// every other entry, so a belief inside one group always picks one of that group's vectors.
AlphaVectors Solver::Policy() const {
  double min_entry = 0;
  for (const Group& g : groups_) {
    for (double x : g.lower.values()) min_entry = std::min(min_entry, x);
  }
  const double fill = min_entry - std::max(1.0, std::abs(min_entry));
  AlphaVectors policy;
  policy.num_states = pomdp_.num_states();
  for (const Group& g : groups_) {
    for (int k = 0; k < g.lower.count(); ++k) {
      AlphaVector v;
      v.action = g.lower.action(k);
      v.values.assign(pomdp_.num_states(), groups_.size() > 1 ? fill : 0.0);
      for (int i = 0; i < g.size(); ++i) v.values[g.states[i]] = g.lower.vec(k)[i];
      policy.vectors.push_back(std::move(v));
    }
  }
  return policy;
}

SolverResult Solver::Result(RunState* run) const {
  SolverResult& result = run->result;
  result.policy = Policy();
  result.termination = run->termination;
  result.lower_bound = run->lower;
  result.upper_bound = run->upper;
  result.gap = RelativeGap(run->lower, run->upper);
  CountVectorsAndPoints(&result.num_vectors, &result.num_belief_points);
  result.iterations = run->iteration;
  result.seconds = Elapsed();
  result.message = TerminationName(run->termination) + " after " + std::to_string(run->iteration) +
                   " trials: lower " + FormatDouble(run->lower) + ", upper " +
                   FormatDouble(run->upper) + ", relative gap " + FormatDouble(result.gap);
  return std::move(result);
}

}  // namespace onral::plan::solver_internal

namespace onral::plan {

void SolverOptions::Validate() const {
  // The field as a caller spells it, then the rule it broke (Ceres' way).
  const auto require = [](bool ok, const char* field, const char* rule) {
    if (!ok)
      throw std::invalid_argument(std::string("SolverOptions::") + field + " must be " + rule);
  };
  require(target_gap >= 0, "target_gap", ">= 0");
  require(max_seconds > 0, "max_seconds", "> 0");
  require(max_iterations >= 0, "max_iterations", ">= 0");
  require(max_depth >= 1, "max_depth", ">= 1");
  require(threads >= 0, "threads", ">= 0");

  const Tuning& t = tuning;
  require(t.min_factored_dims >= 1, "tuning.min_factored_dims", ">= 1");
  require(t.max_factored_dims >= t.min_factored_dims, "tuning.max_factored_dims",
          ">= tuning.min_factored_dims");
  require(t.trial_gap_fraction > 0 && t.trial_gap_fraction < 1, "tuning.trial_gap_fraction",
          "in (0, 1)");
  require(t.lower_trial_period >= 0, "tuning.lower_trial_period", ">= 0");
  require(t.relaxation_grid_points >= 2, "tuning.relaxation_grid_points", ">= 2");
  require(t.pair_grid_points >= 2, "tuning.pair_grid_points", ">= 2");
  require(t.triple_grid_points >= 2, "tuning.triple_grid_points", ">= 2");
  require(t.quad_grid_points >= 2, "tuning.quad_grid_points", ">= 2");
  require(t.product_grid_range > 0, "tuning.product_grid_range", "> 0");
  require(t.relaxation_seconds_fraction >= 0 && t.relaxation_seconds_fraction < 1,
          "tuning.relaxation_seconds_fraction", "in [0, 1)");
  require(t.large_grid_seconds_fraction >= 0 && t.large_grid_seconds_fraction < 1,
          "tuning.large_grid_seconds_fraction", "in [0, 1)");
  require(t.policy_graph_iteration >= 0, "tuning.policy_graph_iteration", ">= 0");
  require(t.policy_graph_growth >= 1, "tuning.policy_graph_growth", ">= 1");
  require(t.policy_graph_mass > 0 && t.policy_graph_mass <= 1, "tuning.policy_graph_mass",
          "in (0, 1]");
  require(t.policy_graph_max_nodes >= 1, "tuning.policy_graph_max_nodes", ">= 1");
  require(t.policy_graph_lookahead_mass >= 0, "tuning.policy_graph_lookahead_mass", ">= 0");
  require(t.policy_graph_quantum >= 0 && t.policy_graph_quantum <= 10,
          "tuning.policy_graph_quantum", "in [0, 10]");
  require(t.policy_graph_controller_mass > 0 && t.policy_graph_controller_mass <= 1,
          "tuning.policy_graph_controller_mass", "in (0, 1]");
  require(t.controller_grid_points == 0 ||
              (t.controller_grid_points >= 3 && t.controller_grid_points % 2 == 1),
          "tuning.controller_grid_points", "0 or odd and >= 3");
  require(t.controller_spacing > 0, "tuning.controller_spacing", "> 0");
  require(t.controller_min_dims >= 1, "tuning.controller_min_dims", ">= 1");
  require(t.controller_seconds_fraction > 0 && t.controller_seconds_fraction <= 1,
          "tuning.controller_seconds_fraction", "in (0, 1]");
  require(t.controller_export_mass > 0 && t.controller_export_mass <= 1,
          "tuning.controller_export_mass", "in (0, 1]");
  require(t.controller_max_vectors >= 1, "tuning.controller_max_vectors", ">= 1");
  require(t.scan_cache_entries >= 0, "tuning.scan_cache_entries", ">= 0");
}

std::string SolverPhaseName(SolverPhase phase) {
  switch (phase) {
    case SolverPhase::kSetup:
      return "setup";
    case SolverPhase::kRelaxations:
      return "relaxations";
    case SolverPhase::kController:
      return "controller";
    case SolverPhase::kTrials:
      return "trials";
    case SolverPhase::kPolicyGraph:
      return "policy_graph";
  }
  return "unknown";
}

std::string TerminationName(Termination termination) {
  switch (termination) {
    case Termination::kConverged:
      return "converged";
    case Termination::kTimeLimit:
      return "time_limit";
    case Termination::kIterationLimit:
      return "iteration_limit";
  }
  return "unknown";
}

SolverResult SolvePomdp(const Pomdp& pomdp, const SolverOptions& options,
                        const SolverCallback& callback) {
  options.Validate();
  if (!(pomdp.discount() < 1)) throw std::invalid_argument("SolvePomdp: discount must be < 1");
  solver_internal::Solver solver(pomdp, options);
  return solver.Run(callback);
}

}  // namespace onral::plan
