// One HSVI trial: down from b0 along the bounds' greedy choices, backing up on the way.
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

// The trial stops where the gap is below the threshold (trial_gap_fraction of the root's gap,
// divided by gamma at every step down), at max_depth, or out of time; its beliefs are backed
// up on the way down (lower_backup_on_descent) and always on the way back up.
void Solver::RunTrial(long iteration, double lower, double upper) {
  const double target_abs = options_.target_gap * std::max(std::abs(lower), std::abs(upper));
  const double epsilon =
      std::max(0.5 * target_abs, options_.tuning.trial_gap_fraction * (upper - lower));
  std::vector<TrialNode> path{{root_group_, root_belief_}};
  double threshold = epsilon;
  for (int depth = 0; depth < options_.max_depth; ++depth) {
    TrialNode& node = path.back();
    Backup backup = DoBackup(node.group, node.belief, options_.tuning.lower_backup_on_descent);
    const double lower_here = Update(node.group, node.belief, backup);
    const Group& g = groups_[node.group];
    double width = Upper(g, node.belief.data()) - lower_here;
    if (width <= threshold || Elapsed() >= options_.max_seconds || StopRequested()) break;
    threshold /= gamma_;
    // Every lower_trial_period-th trial follows the lower bound's greedy action (the policy
    // the solver returns) instead of the upper bound's, so that policy's beliefs get backed up.
    const bool lower_trial = options_.tuning.lower_trial_period > 0 &&
                             iteration % options_.tuning.lower_trial_period == 0;
    const bool by_lower =
        lower_trial && options_.tuning.lower_backup_on_descent && !backup.alpha.empty();
    TrialNode child = ChooseChild(
        node, g.actions[by_lower ? backup.lower_action : backup.upper_action], threshold);
    if (child.group < 0) break;
    path.push_back(std::move(child));
  }
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    Backup backup = DoBackup(it->group, it->belief);
    Update(it->group, it->belief, backup);
  }
}

// The observation of largest weighted excess gap under action `ga`. A branch back to the same
// belief gains nothing from a deeper trial: its node's backup already accounts for it. The
// lower bounds of the others in batches per group.
Solver::TrialNode Solver::ChooseChild(const TrialNode& node, const GroupAction& ga,
                                      double threshold) {
  std::vector<std::vector<double>> taus;
  std::vector<double> probability;
  std::vector<int> next_group;
  for (const Branch& br : ga.branches) {
    std::vector<double> tau(groups_[br.next_group].size(), 0.0);
    double p = 0;
    for (const Entry& e : br.entries) {
      double w = node.belief[e.from] * e.p;
      tau[e.to] += w;
      p += w;
    }
    if (p <= 1e-300 || (br.keeps_belief && options_.tuning.skip_self_loops)) continue;
    taus.push_back(std::move(tau));
    probability.push_back(p);
    next_group.push_back(br.next_group);
  }
  std::vector<const double*> at;
  for (const auto& tau : taus) at.push_back(tau.data());
  std::vector<double> lowers(taus.size(), -std::numeric_limits<double>::infinity());
  std::vector<int> ignored(taus.size(), 0);
  BestVectorsCached(at.data(), next_group.data(), taus.size(), ignored.data(), lowers.data());
  double best_score = 0;
  TrialNode child{-1, {}};
  for (std::size_t c = 0; c < taus.size(); ++c) {
    const int next = next_group[c];
    double excess = (Upper(groups_[next], taus[c].data()) - lowers[c]) - probability[c] * threshold;
    if (excess > best_score) {
      best_score = excess;
      for (double& x : taus[c]) x /= probability[c];
      child = {next, std::move(taus[c])};
    }
  }
  return child;
}

}  // namespace onral::plan::solver_internal
