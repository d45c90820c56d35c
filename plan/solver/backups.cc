// A point-based backup at a belief, and the bounds' updates from it.
#include <numeric>

#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

// Many actions (a backup may take milliseconds): the deadline is checked between them, by one
// meter for both passes.
Solver::Backup Solver::DoBackup(int gi, const std::vector<double>& b, bool with_lower) {
  Backup result;
  WorkMeter meter;
  if (!UpperBackup(gi, b, &meter, &result)) return result;
  if (with_lower) LowerBackup(gi, b, &meter, &result);
  return result;
}

// Every branch of every action (BackupScratch says where): its unnormalised
// successor, whether it can happen, and the upper bound there; false where the deadline cut
// it short.
bool Solver::UpperBackup(int gi, const std::vector<double>& b, WorkMeter* meter, Backup* result) {
  const Group& g = groups_[gi];
  const int n = g.size();
  scratch_.branch_offset.clear();
  scratch_.action_first_branch.assign(1, 0);
  std::size_t total = 0;
  for (const GroupAction& ga : g.actions) {
    for (const Branch& br : ga.branches) {
      scratch_.branch_offset.push_back(total);
      total += groups_[br.next_group].size();
    }
    scratch_.action_first_branch.push_back(static_cast<int>(scratch_.branch_offset.size()));
  }
  scratch_.branch_live.assign(scratch_.branch_offset.size(), 0);
  scratch_.taus.assign(total, 0.0);
  scratch_.action_upper.resize(g.actions.size());
  for (std::size_t k = 0, c = 0; k < g.actions.size(); ++k) {
    const GroupAction& ga = g.actions[k];
    if (meter->Due(n + 4 * ga.branches.size()) && Late(deadline_)) {
      result->complete = false;
      return false;
    }
    double upper = Dot(ga.reward.data(), b.data(), n);
    for (const Branch& br : ga.branches) {
      double* tau = scratch_.taus.data() + scratch_.branch_offset[c];
      double p = 0;
      for (const Entry& e : br.entries) {
        double w = b[e.from] * e.p;
        tau[e.to] += w;
        p += w;
      }
      if (p > 0) {
        scratch_.branch_live[c] = 1;
        upper += gamma_ * Upper(groups_[br.next_group], tau);
      }
      ++c;
    }
    scratch_.action_upper[k] = upper;
  }
  for (std::size_t k = 0; k < g.actions.size(); ++k) {
    if (scratch_.action_upper[k] > result->upper) {
      result->upper = scratch_.action_upper[k];
      result->upper_action = static_cast<int>(k);
    }
  }
  return true;
}

// The lower bound's backup, actions in order of their upper bounds: an action whose upper
// bound is below the best lower value so far cannot be the best (ties go to the first
// action), so with prune_backup_actions its successors are not scanned. An action's
// successors are scanned in batches per group, through the scan cache: the failure branch
// (the same belief for every action) is scanned once. Reads UpperBackup()'s successors.
void Solver::LowerBackup(int gi, const std::vector<double>& b, WorkMeter* meter, Backup* result) {
  const Group& g = groups_[gi];
  const int n = g.size();
  scratch_.action_order.resize(g.actions.size());
  std::iota(scratch_.action_order.begin(), scratch_.action_order.end(), 0);
  std::stable_sort(scratch_.action_order.begin(), scratch_.action_order.end(), [&](int x, int y) {
    return scratch_.action_upper[x] > scratch_.action_upper[y];
  });
  std::vector<double> alpha(n);
  int best_k = -1;
  for (int k : scratch_.action_order) {
    if (options_.tuning.prune_backup_actions && best_k >= 0 &&
        scratch_.action_upper[k] < result->lower)
      break;
    const GroupAction& ga = g.actions[k];
    const int num_branches = static_cast<int>(ga.branches.size());
    std::size_t work = n;  // the scans of its successors (at most)
    for (const Branch& br : ga.branches) work += groups_[br.next_group].lower.num_entries();
    if (best_k >= 0 && meter->Due(work) && Late(deadline_)) break;
    scratch_.batch.clear();
    scratch_.batch_group.clear();
    scratch_.batch_branch.clear();
    scratch_.branch_best.assign(num_branches,
                                0);  // a branch that cannot happen: the group's first vector
    for (int d = 0; d < num_branches; ++d) {
      const int c = scratch_.action_first_branch[k] + d;
      if (!scratch_.branch_live[c]) continue;
      scratch_.batch.push_back(scratch_.taus.data() + scratch_.branch_offset[c]);
      scratch_.batch_group.push_back(ga.branches[d].next_group);
      scratch_.batch_branch.push_back(d);
    }
    scratch_.batch_best.assign(scratch_.batch.size(), 0);
    scratch_.batch_value.resize(scratch_.batch.size());
    BestVectorsCached(scratch_.batch.data(), scratch_.batch_group.data(), scratch_.batch.size(),
                      scratch_.batch_best.data(), scratch_.batch_value.data());
    for (std::size_t u = 0; u < scratch_.batch.size(); ++u) {
      scratch_.branch_best[scratch_.batch_branch[u]] = scratch_.batch_best[u];
    }
    alpha = ga.reward;
    for (int d = 0; d < num_branches; ++d) {
      const Branch& br = ga.branches[d];
      const double* w = groups_[br.next_group].lower.vec(scratch_.branch_best[d]);
      for (const Entry& e : br.entries) alpha[e.from] += gamma_ * e.p * w[e.to];
    }
    const double lower = Dot(alpha.data(), b.data(), n);
    if (best_k < 0 || lower > result->lower || (lower == result->lower && k < best_k)) {
      best_k = k;
      result->lower = lower;
      result->alpha = alpha;
      result->alpha_action = ga.action;
      result->lower_action = k;
    }
  }
}

double Solver::Update(int gi, const std::vector<double>& b, const Backup& backup) {
  Group& g = groups_[gi];
  const double eps = 1e-12 * scale_;
  double lower = LowerCached(gi, b.data());
  if (!backup.complete) return lower;
  if (!backup.alpha.empty() && backup.lower > lower + eps) {
    g.lower.Add(backup.alpha, backup.alpha_action, true);  // it beats every vector at b
    lower = backup.lower;  // what a scan now gives: the other vectors are below it at b
  }
  if (backup.upper < Upper(g, b.data()) - eps) g.upper.Improve(b, backup.upper);
  return lower;
}

// Drops the sawtooth points that no bound evaluation used since the last prune; the root's
// bound may rise, but the reported one never does. Alpha vectors go only when pointwise
// dominated (VectorStore::Add()): a vector that no backup chose lately may still be the plan behind
// the root's, and dropping such vectors left the returned greedy policy below its own lower
// bound (Solver.PrunedVectorsKeepThePolicyWorthItsBound).
void Solver::PruneUnused() {
  for (Group& g : groups_) g.upper.PruneUnused();
  Upper(groups_[root_group_], root_belief_.data());
}

}  // namespace onral::plan::solver_internal
