// The policy graph passes of a solve: their schedule beside the trials, each on a copy of the
// solver (PolicyGraphBound), and their vectors merged back.
#include <algorithm>
#include <cmath>
#include <utility>

#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

void Solver::EvaluatePolicyGraph(double min_mass, long max_nodes, Clock::time_point deadline) {
  PolicyGraphInputs inputs;
  inputs.solver = View();
  inputs.quantized = graph_quantized_;
  inputs.scan = [this](const std::vector<int>& ids, const std::vector<const double*>& at,
                       std::vector<int>* best, std::vector<double>* value,
                       const std::function<int(int)>& group_of, Clock::time_point d) {
    return ScanBeliefs(ids, at, best, value, group_of, d);
  };
  inputs.backup_action = [this](int gi, const std::vector<double>& b) {
    const Backup backup = DoBackup(gi, b);
    return backup.alpha.empty() ? -1 : backup.lower_action;
  };
  PolicyGraphBound(std::move(inputs)).Evaluate(min_mass, max_nodes, deadline);
}

// The passes' schedule. With an iteration limit a pass starts at the trials k, k * growth,
// k * growth^2, ... and is merged at the next of them (waiting if need be; on one thread the
// pass runs then), so the result does not depend on the thread count or the machine's speed.
// Under a time limit only, a pass is merged as soon as it is done and the next one starts.
void Solver::ScheduleGraphPass(RunState* run) {
  if (run->free_running) {
    if (run->graph && run->graph->pass.done()) FinishGraphPass(run);
    if (!run->graph && run->iteration >= options_.tuning.policy_graph_iteration)
      StartGraphPass(run);
  } else if (run->iteration >= run->next_graph) {
    FinishGraphPass(run);
    StartGraphPass(run);
    run->next_graph = std::max(run->next_graph + 1,
                               static_cast<long>(std::ceil(static_cast<double>(run->next_graph) *
                                                           options_.tuning.policy_graph_growth)));
  }
}

// A pass runs on a copy of the solver taken now (vectors, points; the grids shared), on a
// thread of its own where there are two, while the trials go on. Under a time limit only, a
// pass that the last pass's time would take past the limit gets a larger mass threshold in
// proportion (fewer nodes), so that it ends in time instead of being cut short.
void Solver::StartGraphPass(RunState* run) {
  run->graph = std::make_unique<GraphPass>();
  GraphPass& graph = *run->graph;
  const double mass = graph_quantized_ ? options_.tuning.policy_graph_controller_mass
                                       : options_.tuning.policy_graph_mass;
  graph.min_mass = mass;
  if (run->free_running) {
    const double left = options_.max_seconds - Elapsed(), need = 1.25 * run->last_pass_seconds;
    if (need > left) graph.min_mass = std::min(1.0, mass * need / std::max(left, 1e-3));
  }
  ScanCache cache;
  std::swap(cache, cache_);  // not copied: the copy gets a smaller one of its own
  graph.copy = std::make_unique<Solver>(*this);
  std::swap(cache, cache_);
  Solver& copy = *graph.copy;
  copy.options_.threads = run->concurrent ? 1 : options_.threads;
  copy.stop_ = &graph.pass.stop();
  copy.phase_ = SolverPhase::kPolicyGraph;
  for (const Group& g : copy.groups_) graph.serials.push_back(g.lower.next_serial());
  // The graph's scan cache, handed from pass to pass: a pass's graph is mostly the last one's,
  // so its scans find their beliefs there and scan only the vectors added since. Its entries
  // are valid here too: a pass remembers scans only before it adds vectors (so their serials
  // are this solver's), and what this solver dropped since is handled as in any hit.
  if (!cache_.empty()) {
    if (run->graph_cache.empty()) {
      copy.cache_ = ScanCache(std::min<std::size_t>(cache_.limit(), std::size_t{1} << 18));
    } else {
      copy.cache_ = std::move(run->graph_cache);
    }
  }
  const Clock::time_point deadline = deadline_;
  graph.pass.Start(
      [this, deadline, pass = &graph](const std::atomic<bool>&) {
        const auto begin = Clock::now();
        pass->copy->EvaluatePolicyGraph(pass->min_mass, options_.tuning.policy_graph_max_nodes,
                                        deadline);
        pass->seconds = std::chrono::duration<double>(Clock::now() - begin).count();
      },
      run->concurrent);
}

void Solver::FinishGraphPass(RunState* run) {
  if (!run->graph) return;
  run->graph->pass.Finish();
  run->last_pass_seconds = run->graph->seconds;
  run->graph_cache = std::move(run->graph->copy->cache_);
  MergeGraphVectors(*run->graph->copy, run->graph->serials);
  run->graph.reset();
}

// By serial numbers, in O(vectors): the snapshot's vectors the copy dropped (dominated by what
// the graph added) go, the trials' vectors since the snapshot stay, the graph's vectors come
// last with new serials.
void Solver::MergeGraphVectors(const Solver& copy, const std::vector<long>& serials) {
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    const Group& c = copy.groups_[gi];
    const long snapshot = serials[gi];
    int j = 0;
    g.lower.Keep([&](int k) {
      const long serial = g.lower.serials()[k];
      if (serial >= snapshot) return true;
      while (j < c.lower.count() && c.lower.serials()[j] < serial) ++j;
      return j < c.lower.count() && c.lower.serials()[j] == serial;
    });
    const int first_added = c.lower.FirstFrom(snapshot);
    for (int k = first_added; k < c.lower.count(); ++k)
      g.lower.Append(c.lower.vec(k), c.lower.action(k));
  }
}

// The pass under way when the trials end, merged: the lower bound may rise, and reach the
// target gap.
void Solver::MergeLastGraphPass(RunState* run) {
  FinishGraphPass(run);
  const double before = run->lower;
  run->lower = std::max(run->lower, Lower(groups_[root_group_], root_belief_.data()));
  if (run->termination != Termination::kConverged &&
      RelativeGap(run->lower, run->upper) <= options_.target_gap) {
    run->termination = Termination::kConverged;
  }
  if (run->lower > before) Report(*run);
}

}  // namespace onral::plan::solver_internal
