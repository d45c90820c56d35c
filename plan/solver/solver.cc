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
#include <vector>

#include "common/atomic_file.h"
#include "common/check.h"
#include "common/format.h"
#include "common/parallel.h"
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

void Solver::BuildGroups() {
  const int S = pomdp_.num_states(), A = pomdp_.num_actions(), Z = pomdp_.num_observations();
  std::vector<int> parent(S);
  std::iota(parent.begin(), parent.end(), 0);
  auto unite = [&](int a, int b) {
    a = FindRoot(parent, a);
    b = FindRoot(parent, b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  };
  if (!options_.exploit_observable) {
    for (int s = 1; s < S; ++s) unite(0, s);
  }
  int first = -1;
  for (int s = 0; s < S; ++s) {
    if (pomdp_.initial_belief()[s] > 0) {
      if (first < 0) first = s; else unite(first, s);
    }
  }
  // Merge until every (group, action, observation) leads into a single group. Out of time:
  // one group of all states (always a valid split, as exploit_observable = false).
  WorkMeter meter;
  bool late = false;
  for (bool changed = true; changed && !late;) {
    changed = false;
    std::vector<std::vector<int>> members(S);
    for (int s = 0; s < S; ++s) members[FindRoot(parent, s)].push_back(s);
    for (int r = 0; r < S && !late; ++r) {
      if (members[r].empty()) continue;
      for (int a = 0; a < A && !late; ++a) {
        if (meter.Due(static_cast<std::size_t>(Z) * members[r].size()) && Late(deadline_)) late = true;
        for (int z = 0; z < Z; ++z) {
          int target = -1;
          for (int s : members[r]) {
            for (const Transition& t : pomdp_.transitions(a, s)) {
              if (t.probability > 0 && pomdp_.observation_probability(a, t.state, z) > 0) {
                if (target < 0) target = t.state; else changed |= unite(target, t.state);
              }
            }
          }
        }
      }
    }
  }
  if (late) {
    for (int s = 1; s < S; ++s) unite(0, s);
  }
  group_of_.assign(S, -1);
  local_.assign(S, -1);
  std::vector<int> root_to_group(S, -1);
  for (int s = 0; s < S; ++s) {
    int r = FindRoot(parent, s);
    if (root_to_group[r] < 0) {
      root_to_group[r] = static_cast<int>(groups_.size());
      groups_.emplace_back();
    }
    Group& g = groups_[root_to_group[r]];
    group_of_[s] = root_to_group[r];
    local_[s] = g.size();
    g.states.push_back(s);
  }
  group_legal_.assign(groups_.size(), std::vector<char>(A, 0));
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (pomdp_.legal(s, a)) group_legal_[group_of_[s]][a] = 1;
    }
  }
  root_group_ = group_of_[first];
  root_belief_.assign(groups_[root_group_].size(), 0.0);
  for (int s = 0; s < S; ++s) {
    if (pomdp_.initial_belief()[s] > 0) root_belief_[local_[s]] = pomdp_.initial_belief()[s];
  }
}

void Solver::BuildBranches() {
  const int A = pomdp_.num_actions(), Z = pomdp_.num_observations();
  double max_abs = 0;
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    Group& g = groups_[gi];
    for (int a = 0; a < A; ++a) {
      if (!group_legal_[gi][a]) continue;
      GroupAction ga;
      ga.action = a;
      for (int s : g.states) {
        ga.reward.push_back(pomdp_.reward(s, a));
        max_abs = std::max(max_abs, std::abs(pomdp_.reward(s, a)));
      }
      for (int z = 0; z < Z; ++z) {
        Branch br;
        br.observation = z;
        br.next_group = -1;
        for (int i = 0; i < g.size(); ++i) {
          for (const Transition& t : pomdp_.transitions(a, g.states[i])) {
            double p = t.probability * pomdp_.observation_probability(a, t.state, z);
            if (p <= 0) continue;
            if (br.next_group < 0) br.next_group = group_of_[t.state];
            ONRAL_CHECK(br.next_group == group_of_[t.state]);
            br.entries.push_back({i, local_[t.state], p});
          }
        }
        if (br.entries.empty()) continue;
        // The same group, every state to itself with one likelihood: tau(b, a, z) = b.
        if (br.next_group == gi && static_cast<int>(br.entries.size()) == g.size()) {
          std::vector<char> seen(g.size(), 0);
          br.keeps_belief = true;
          for (const Entry& e : br.entries) {
            if (e.from != e.to || seen[e.from] || std::abs(e.p - br.entries[0].p) > 1e-12) br.keeps_belief = false;
            seen[e.from] = 1;
          }
        }
        ga.branches.push_back(std::move(br));
      }
      g.actions.push_back(std::move(ga));
    }
    ONRAL_CHECK(!g.actions.empty());
  }
  scale_ = std::max(1.0, max_abs / (1 - gamma_));
}

// A group is factored when its size is 2^N and every branch into it comes from a factored
// group of the same size, keeps the local state (y static) and has a likelihood over y that
// is a product of per-bit factors (O = prod_i Theta_i); the initial belief, if in it, is a
// product too. Then every reachable belief in it is a product of per-bit marginals.
void Solver::DetectFactored() {
  if (!options_.factored_upper_bound && options_.relaxations.empty()) return;
  const int num_groups = static_cast<int>(groups_.size());
  std::vector<int> dims(num_groups, -1);
  for (int gi = 0; gi < num_groups; ++gi) {
    const int n = groups_[gi].size();
    if (n < 2 || (n & (n - 1)) != 0) continue;
    int d = 0;
    while ((1 << d) < n) ++d;
    if (d <= options_.max_factored_dims) dims[gi] = d;
  }
  auto rank_one = [](const std::vector<double>& l, int d) {
    double total = 0, largest = 0;
    for (double x : l) {
      total += x;
      largest = std::max(largest, std::abs(x));
    }
    if (total <= 0) return false;
    std::vector<double> f(d, 0.0);
    for (std::size_t y = 0; y < l.size(); ++y) {
      for (int i = 0; i < d; ++i) {
        if ((y >> i) & 1) f[i] += l[y];
      }
    }
    for (std::size_t y = 0; y < l.size(); ++y) {
      double product = total;
      for (int i = 0; i < d; ++i) product *= ((y >> i) & 1) ? f[i] / total : 1 - f[i] / total;
      if (std::abs(product - l[y]) > 1e-9 * largest) return false;
    }
    return true;
  };
  // Groups that b0 cannot reach do not constrain the others.
  std::vector<char> reachable(num_groups, 0);
  std::vector<int> stack{root_group_};
  reachable[root_group_] = 1;
  while (!stack.empty()) {
    const int gi = stack.back();
    stack.pop_back();
    for (const GroupAction& ga : groups_[gi].actions) {
      for (const Branch& br : ga.branches) {
        if (!reachable[br.next_group]) {
          reachable[br.next_group] = 1;
          stack.push_back(br.next_group);
        }
      }
    }
  }
  WorkMeter meter;  // out of time: no group is taken as factored (the general sawtooth)
  for (bool changed = true; changed;) {
    changed = false;
    if (meter.Due(num_groups) && Late(deadline_)) return;
    if (dims[root_group_] >= 0 && !rank_one(root_belief_, dims[root_group_])) {
      dims[root_group_] = -1;
      changed = true;
    }
    for (int gi = 0; gi < num_groups; ++gi) {
      if (!reachable[gi]) continue;
      if (meter.Due(groups_[gi].actions.size() * groups_[gi].size()) && Late(deadline_)) return;
      for (const GroupAction& ga : groups_[gi].actions) {
        for (const Branch& br : ga.branches) {
          const int next = br.next_group;
          if (dims[next] < 0) continue;
          bool ok = dims[gi] == dims[next];
          std::vector<double> l(groups_[next].size(), 0.0);
          for (const Entry& e : br.entries) {
            if (e.from != e.to) ok = false;
            if (ok) l[e.from] += e.p;
          }
          if (ok && rank_one(l, dims[next])) continue;
          dims[next] = -1;
          changed = true;
        }
      }
    }
  }
  for (int gi = 0; gi < num_groups; ++gi) {
    if (!reachable[gi]) dims[gi] = -1;
  }
  factored_dims_ = dims;
}

void Solver::AddAlpha(Group& g, const std::vector<double>& v, int action, bool better_somewhere) {
  const int n = g.size();
  // Skip if an existing vector dominates it pointwise; drop those it dominates.
  for (int k = 0; k < g.num_alpha() && !better_somewhere; ++k) {
    const double* w = g.vec(k);
    bool dominates_new = true;
    for (int i = 0; i < n && dominates_new; ++i) dominates_new = w[i] >= v[i];
    if (dominates_new) return;
  }
  dominated_.resize(g.num_alpha());
  if (Dominated(v.data(), SumInOrder(v.data(), n), Largest(v.data(), n), g.alpha.data(), g.alpha_sum.data(),
                g.alpha_max.data(), g.num_alpha(), n, dominated_.data()) > 0) {
    KeepVectors(g, [&](int k) { return !dominated_[k]; });
  }
  AppendVector(g, v.data(), action);
}

// Drops the sawtooth points that no bound evaluation used since the last prune; the root's
// bound may rise, but the reported one never does. Alpha vectors go only when pointwise
// dominated (AddAlpha()): a vector that no backup chose lately may still be the plan behind
// the root's, and dropping such vectors left the returned greedy policy below its own lower
// bound (Solver.PrunedVectorsKeepThePolicyWorthItsBound).
void Solver::PruneUnused() {
  for (Group& g : groups_) {
    if (static_cast<int>(g.points.size()) < std::max(64, 2 * g.points_after_prune)) continue;
    std::vector<UpperPoint> kept;
    for (auto& pt : g.points) {
      if (pt.uses == 0) continue;
      pt.uses = 0;
      kept.push_back(std::move(pt));
    }
    g.points = std::move(kept);
    IndexPoints(g);
    g.points_after_prune = static_cast<int>(g.points.size());
  }
  Upper(groups_[root_group_], root_belief_.data());
}

// Per state: every legal action is a self-loop with reward 0.
std::vector<char> Solver::AbsorbingStates() const {
  const int S = pomdp_.num_states(), A = pomdp_.num_actions();
  std::vector<char> absorbing(S, 1);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (!GroupLegal(s, a)) continue;
      const auto& row = pomdp_.transitions(a, s);
      if (pomdp_.reward(s, a) != 0 || row.size() != 1 || row[0].state != s) absorbing[s] = 0;
    }
  }
  return absorbing;
}

void Solver::InitLower() {
  const int S = pomdp_.num_states(), A = pomdp_.num_actions();
  double min_reward = std::numeric_limits<double>::infinity();
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (GroupLegal(s, a)) min_reward = std::min(min_reward, pomdp_.reward(s, a));
    }
  }
  const double worst = min_reward / (1 - gamma_);
  const double tolerance = 1e-10 * scale_;
  const std::vector<char> absorbing = AbsorbingStates();
  // Blind policy "repeat a while legal (then anything)": a valid lower bound per action (for
  // an action that ends the episode, its exact value). An absorbing state is worth 0 whatever
  // is done there. Each iterate from `worst` up is a valid bound, so the deadline may cut the
  // iteration short; out of time, the actions left get no vector.
  WorkMeter meter;
  bool late = false;
  for (int a = 0; a < A && !late; ++a) {
    std::size_t entries = 0;  // AddAlpha()'s dominance tests: one pass over the vectors
    for (const Group& g : groups_) entries += g.alpha.size();
    if ((a == 0 || meter.Due(entries)) && Late(deadline_)) break;  // asked at least once
    std::vector<double> v(S, worst), next(S);
    for (int s = 0; s < S; ++s) {
      if (absorbing[s]) v[s] = 0;
    }
    for (int iteration = 0; iteration < 100000; ++iteration) {
      if (meter.Due(S + groups_.size()) && Late(deadline_)) {
        late = true;
        break;
      }
      double change = 0;
      for (int s = 0; s < S; ++s) {
        if (absorbing[s]) {
          next[s] = 0;
          continue;
        }
        if (!GroupLegal(s, a)) {
          next[s] = worst;
          continue;
        }
        double q = pomdp_.reward(s, a);
        for (const Transition& t : pomdp_.transitions(a, s)) q += gamma_ * t.probability * v[t.state];
        next[s] = q;
        change = std::max(change, std::abs(q - v[s]));
      }
      v.swap(next);
      if (change < tolerance) break;
    }
    for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
      if (!group_legal_[gi][a]) continue;
      Group& g = groups_[gi];
      std::vector<double> local(g.size());
      for (int i = 0; i < g.size(); ++i) local[i] = v[g.states[i]];
      AddAlpha(g, local, a);
    }
  }
  // A group still without a vector (cut short): `worst`, below any plan's value, under one of
  // its actions, so that every group has a lower bound.
  for (Group& g : groups_) {
    if (g.num_alpha() > 0) continue;
    std::vector<double> local(g.size());
    for (int i = 0; i < g.size(); ++i) local[i] = absorbing[g.states[i]] ? 0.0 : worst;
    AddAlpha(g, local, g.actions[0].action);
  }
}

void Solver::InitUpper() {
  const int S = pomdp_.num_states(), A = pomdp_.num_actions();
  const double tolerance = 1e-10 * scale_;
  double max_reward = -std::numeric_limits<double>::infinity();
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (GroupLegal(s, a)) max_reward = std::max(max_reward, pomdp_.reward(s, a));
    }
  }
  const std::vector<char> absorbing = AbsorbingStates();
  // MDP value iteration from above: each iterate is an upper bound (so the deadline may end
  // it, between sweeps or within one: `next` is then dropped).
  std::vector<double> v(S), next(S);
  for (int s = 0; s < S; ++s) v[s] = absorbing[s] ? 0.0 : max_reward / (1 - gamma_);
  WorkMeter meter;
  bool late = false;
  for (int iteration = 0; iteration < 100000 && !late; ++iteration) {
    double change = 0;
    for (int s = 0; s < S && !late; ++s) {
      late = meter.Due(A) && Late(deadline_);
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < A; ++a) {
        if (!GroupLegal(s, a)) continue;
        double q = pomdp_.reward(s, a);
        for (const Transition& t : pomdp_.transitions(a, s)) q += gamma_ * t.probability * v[t.state];
        best = std::max(best, q);
      }
      next[s] = absorbing[s] ? 0.0 : best;
      change = std::max(change, std::abs(next[s] - v[s]));
    }
    if (late) break;
    v.swap(next);
    if (change < tolerance) break;
  }
  // Fast informed bound per group, started from the MDP bound (so it only decreases).
  std::vector<std::vector<std::vector<double>>> q(groups_.size());  // [g][action idx][local]
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    q[gi].assign(g.actions.size(), std::vector<double>(g.size()));
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (int i = 0; i < g.size(); ++i) {
        int s = g.states[i], a = g.actions[k].action;
        double value = pomdp_.reward(s, a);
        for (const Transition& t : pomdp_.transitions(a, s)) value += gamma_ * t.probability * v[t.state];
        q[gi][k][i] = value;
      }
    }
  }
  // Each sweep's values are upper bounds entry by entry (the min with the last ones), so a
  // sweep the deadline cuts short keeps what it updated.
  const auto deadline = std::min<Clock::time_point>(
      deadline_, Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(0.2 * options_.max_seconds)));
  for (int iteration = 0; iteration < 100000 && !late && !Late(deadline); ++iteration) {
    double change = 0;
    auto updated = q;
    for (std::size_t gi = 0; gi < groups_.size() && !late; ++gi) {
      Group& g = groups_[gi];
      for (std::size_t k = 0; k < g.actions.size() && !late; ++k) {
        const GroupAction& ga = g.actions[k];
        std::size_t work = 0;
        for (const Branch& br : ga.branches) work += q[br.next_group].size() * (br.entries.size() + g.size());
        if (meter.Due(work) && Late(deadline)) {
          late = true;
          break;
        }
        std::vector<double> value = ga.reward;
        for (const Branch& br : ga.branches) {
          const auto& qn = q[br.next_group];
          // For each start state: max over next actions of sum_s' p Q(s', a').
          std::vector<double> best(g.size(), -std::numeric_limits<double>::infinity());
          for (const auto& qa : qn) {
            std::vector<double> sum(g.size(), 0.0);
            for (const Entry& e : br.entries) sum[e.from] += e.p * qa[e.to];
            for (int i = 0; i < g.size(); ++i) best[i] = std::max(best[i], sum[i]);
          }
          std::vector<char> touched(g.size(), 0);
          for (const Entry& e : br.entries) touched[e.from] = 1;
          for (int i = 0; i < g.size(); ++i) {
            if (touched[i]) value[i] += gamma_ * best[i];
          }
        }
        for (int i = 0; i < g.size(); ++i) {
          double nv = std::min(value[i], q[gi][k][i]);
          change = std::max(change, q[gi][k][i] - nv);
          updated[gi][k][i] = nv;
        }
      }
    }
    q.swap(updated);
    if (change < tolerance) break;
  }
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    g.corner.assign(g.size(), -std::numeric_limits<double>::infinity());
    for (const auto& qa : q[gi]) {
      for (int i = 0; i < g.size(); ++i) g.corner[i] = std::max(g.corner[i], qa[i]);
    }
    if (!factored_dims_.empty() && factored_dims_[gi] >= 0) {
      g.factored = options_.factored_upper_bound && factored_dims_[gi] >= options_.min_factored_dims;
      g.marginals.assign(factored_dims_[gi], 0.0);
      odds_.resize(std::max(odds_.size(), 4 * g.marginals.size()));
    }
  }
}

Solver::Backup Solver::DoBackup(int gi, const std::vector<double>& b, bool with_lower) {
  const Group& g = groups_[gi];
  const int n = g.size();
  Backup result;
  // Every branch of every action (action k's from action_first_branch_[k]): its unnormalised
  // successor, whether it can happen, and the upper bound there.
  branch_offset_.clear();
  action_first_branch_.assign(1, 0);
  std::size_t total = 0;
  for (const GroupAction& ga : g.actions) {
    for (const Branch& br : ga.branches) {
      branch_offset_.push_back(total);
      total += groups_[br.next_group].size();
    }
    action_first_branch_.push_back(static_cast<int>(branch_offset_.size()));
  }
  branch_live_.assign(branch_offset_.size(), 0);
  taus_.assign(total, 0.0);
  action_upper_.resize(g.actions.size());
  // Many actions (a backup may take milliseconds): the deadline is checked between them.
  WorkMeter meter;
  for (std::size_t k = 0, c = 0; k < g.actions.size(); ++k) {
    const GroupAction& ga = g.actions[k];
    if (meter.Due(n + 4 * ga.branches.size()) && Late(deadline_)) {
      result.complete = false;
      return result;
    }
    double upper = Dot(ga.reward.data(), b.data(), n);
    for (const Branch& br : ga.branches) {
      double* tau = taus_.data() + branch_offset_[c];
      double p = 0;
      for (const Entry& e : br.entries) {
        double w = b[e.from] * e.p;
        tau[e.to] += w;
        p += w;
      }
      if (p > 0) {
        branch_live_[c] = 1;
        upper += gamma_ * Upper(groups_[br.next_group], tau);
      }
      ++c;
    }
    action_upper_[k] = upper;
  }
  for (std::size_t k = 0; k < g.actions.size(); ++k) {
    if (action_upper_[k] > result.upper) {
      result.upper = action_upper_[k];
      result.upper_action = static_cast<int>(k);
    }
  }
  if (!with_lower) return result;
  // The lower bound's backup, actions in order of their upper bounds: an action whose upper
  // bound is below the best lower value so far cannot be the best (ties go to the first
  // action), so with prune_backup_actions its successors are not scanned. An action's
  // successors are scanned in batches per group, through the scan cache: the failure branch
  // (the same belief for every action) is scanned once.
  action_order_.resize(g.actions.size());
  std::iota(action_order_.begin(), action_order_.end(), 0);
  std::stable_sort(action_order_.begin(), action_order_.end(),
                   [&](int x, int y) { return action_upper_[x] > action_upper_[y]; });
  std::vector<double> alpha(n);
  int best_k = -1;
  for (int k : action_order_) {
    if (options_.prune_backup_actions && best_k >= 0 && action_upper_[k] < result.lower) break;
    const GroupAction& ga = g.actions[k];
    const int num_branches = static_cast<int>(ga.branches.size());
    std::size_t work = n;  // the scans of its successors (at most)
    for (const Branch& br : ga.branches) work += groups_[br.next_group].alpha.size();
    if (best_k >= 0 && meter.Due(work) && Late(deadline_)) break;
    batch_.clear();
    batch_group_.clear();
    batch_branch_.clear();
    branch_best_.assign(num_branches, 0);  // a branch that cannot happen: the group's first vector
    for (int d = 0; d < num_branches; ++d) {
      const int c = action_first_branch_[k] + d;
      if (!branch_live_[c]) continue;
      batch_.push_back(taus_.data() + branch_offset_[c]);
      batch_group_.push_back(ga.branches[d].next_group);
      batch_branch_.push_back(d);
    }
    batch_best_.assign(batch_.size(), 0);
    batch_value_.resize(batch_.size());
    BestVectorsCached(batch_.data(), batch_group_.data(), batch_.size(), batch_best_.data(), batch_value_.data());
    for (std::size_t u = 0; u < batch_.size(); ++u) {
      branch_best_[batch_branch_[u]] = batch_best_[u];
    }
    alpha = ga.reward;
    for (int d = 0; d < num_branches; ++d) {
      const Branch& br = ga.branches[d];
      const double* w = groups_[br.next_group].vec(branch_best_[d]);
      for (const Entry& e : br.entries) alpha[e.from] += gamma_ * e.p * w[e.to];
    }
    const double lower = Dot(alpha.data(), b.data(), n);
    if (best_k < 0 || lower > result.lower || (lower == result.lower && k < best_k)) {
      best_k = k;
      result.lower = lower;
      result.alpha = alpha;
      result.alpha_action = ga.action;
      result.lower_action = k;
    }
  }
  return result;
}

double Solver::Update(int gi, const std::vector<double>& b, const Backup& backup) {
  Group& g = groups_[gi];
  const double eps = 1e-12 * scale_;
  double lower = LowerCached(gi, b.data());
  if (!backup.complete) return lower;
  if (!backup.alpha.empty() && backup.lower > lower + eps) {
    AddAlpha(g, backup.alpha, backup.alpha_action, true);  // it beats every vector at b
    lower = backup.lower;  // what a scan now gives: the other vectors are below it at b
  }
  if (backup.upper < Upper(g, b.data()) - eps) {
    int support = 0, at = -1;
    for (int i = 0; i < g.size(); ++i) {
      if (b[i] > 0) {
        ++support;
        at = i;
      }
    }
    if (support == 1) {
      // A corner improves: re-express every point against the new corners.
      std::vector<double> values;
      for (const auto& pt : g.points) values.push_back(pt.delta + Dot(g.corner.data(), pt.belief.data(), g.size()));
      g.corner[at] = std::min(g.corner[at], backup.upper);
      std::vector<UpperPoint> kept;
      for (std::size_t k = 0; k < g.points.size(); ++k) {
        g.points[k].delta = values[k] - Dot(g.corner.data(), g.points[k].belief.data(), g.size());
        if (g.points[k].delta < 0) kept.push_back(std::move(g.points[k]));
      }
      g.points = std::move(kept);
      SortPoints(g);
    } else {
      UpperPoint pt;
      pt.belief = b;
      pt.delta = backup.upper - Dot(g.corner.data(), b.data(), g.size());
      if (pt.delta < 0) {
        auto at = std::upper_bound(g.points.begin(), g.points.end(), pt.delta,
                                   [](double d, const UpperPoint& q) { return d < q.delta; });
        if (g.factored) InsertColumns(g, static_cast<std::size_t>(at - g.points.begin()), pt);
        g.points.insert(at, std::move(pt));
      }
    }
  }
  return lower;
}

SolverResult Solver::Run(const SolverCallback& callback) {
  const auto start = start_;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  if (options_.scan_cache_entries > 0) {
    cache_limit_ = 1;
    while (cache_limit_ < static_cast<std::size_t>(options_.scan_cache_entries)) cache_limit_ *= 2;
    ResetCache(4096);
  }
  InitLower();
  InitUpper();
  SolverResult result;
  phase_ = SolverPhase::kRelaxations;
  grids_->resize(options_.relaxations.size());
  product_grids_->resize(options_.relaxations.size());
  const auto relaxation_deadline =
      start + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double>(options_.relaxation_seconds_fraction * options_.max_seconds));
  const bool concurrent = ParallelThreads(2, options_.threads) >= 2;
  const bool free_running = concurrent && options_.max_iterations == 0;
  if (options_.max_iterations == 0) grid_tolerance_ = kTimeLimitedGridTolerance;
  // Under a time limit only, on two threads or more, grids of 4 bits (the N=4 model's own,
  // about 4.5 s) are computed on a thread of their own while the trials start with the others
  // and attached when done: an easy model does not wait for them. With an iteration limit
  // every grid comes first, so that the result does not depend on the machine's speed.
  const bool background_grids = free_running;
  struct LateGrids {
    std::vector<int> indices;
    std::vector<RelaxationTerms> prepared;
    std::vector<char> ok;
    std::thread thread;
    std::atomic<bool> done{false}, stop{false};
    std::exception_ptr error;
    ~LateGrids() {  // the solve ended first: stop the sweeps
      stop = true;
      if (thread.joinable()) thread.join();
    }
  } late_grids;
  if (!factored_dims_.empty()) {
    // Side by side (each grid is the same whichever thread computes it), the largest models
    // first where there are several threads (a 4-D grid takes longer than all the others
    // together), attached in order.
    const std::size_t count = options_.relaxations.size();
    const int parallel = ParallelThreads(count, options_.threads);
    std::vector<RelaxationTerms> prepared(count);
    std::vector<char> ok(count, 0);
    std::vector<std::size_t> order(count);
    for (std::size_t k = 0; k < count; ++k) order[k] = k;
    auto states = [&](std::size_t k) {
      const auto& q = options_.relaxations[k].pomdp;
      return q ? q->num_states() : 0;
    };
    if (parallel > 1) {  // one thread: the largest last, after the others' shares
      std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return states(a) > states(b); });
    }
    const auto large_deadline = std::max(
        relaxation_deadline,
        start + std::chrono::duration_cast<Clock::duration>(
                    std::chrono::duration<double>(options_.large_grid_seconds_fraction * options_.max_seconds)));
    std::vector<char> deferred(count, 0);
    RunParallel(count, parallel, [&](std::size_t position) {
      const std::size_t k = order[position];
      const int remaining = static_cast<int>((count - position + parallel - 1) / parallel);
      bool later = false;
      ok[k] = PrepareRelaxation(static_cast<int>(k), remaining, relaxation_deadline, large_deadline, &prepared[k],
                                background_grids, &later);
      deferred[k] = later;
    });
    for (std::size_t k = 0; k < count; ++k) {
      if (deferred[k]) late_grids.indices.push_back(static_cast<int>(k));
      if (!ok[k]) continue;
      AttachRelaxation(prepared[k]);
      ++result.num_relaxations_used;
    }
    if (!late_grids.indices.empty()) {
      late_grids.prepared.resize(late_grids.indices.size());
      late_grids.ok.assign(late_grids.indices.size(), 0);
      late_grids.thread = std::thread([this, &late_grids, large_deadline] {
        try {
          for (std::size_t j = 0; j < late_grids.indices.size() && !late_grids.stop; ++j) {
            late_grids.ok[j] = PrepareRelaxation(late_grids.indices[j], 1, large_deadline, large_deadline,
                                                 &late_grids.prepared[j], false, nullptr, &late_grids.stop);
          }
        } catch (...) {
          late_grids.error = std::current_exception();
        }
        late_grids.done = true;
      });
    }
  }
  // Attaches the grids computed beside the trials once they are done (the upper bound only
  // tightens: each is a valid bound of its own).
  auto attach_late_grids = [&] {
    late_grids.thread.join();
    if (late_grids.error) std::rethrow_exception(late_grids.error);
    for (std::size_t j = 0; j < late_grids.indices.size(); ++j) {
      if (!late_grids.ok[j]) continue;
      AttachRelaxation(late_grids.prepared[j]);
      ++result.num_relaxations_used;
    }
    late_grids.indices.clear();
  };
  if (options_.controller_grid_points > 0) {
    phase_ = SolverPhase::kController;
    result.controller_vectors = ControllerLowerBound(std::min<Clock::time_point>(
        deadline_, Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                      options_.controller_seconds_fraction * options_.max_seconds))));
    graph_quantized_ = result.controller_vectors > 0;
  }
  phase_ = SolverPhase::kTrials;
  result.num_groups = static_cast<int>(groups_.size());
  for (const Group& g : groups_) {
    result.num_factored_groups += g.factored ? 1 : 0;
    result.num_decomposed_groups += g.decomposition.empty() && g.subsets.empty() ? 0 : 1;
  }
  double lower = Lower(groups_[root_group_], root_belief_.data());
  double upper = Upper(groups_[root_group_], root_belief_.data());
  auto relative = [](double lo, double up) {
    double denominator = std::max(std::abs(lo), std::abs(up));
    return denominator > 0 ? (up - lo) / denominator : 0.0;
  };
  auto counts = [&](int* vectors, int* points) {
    *vectors = *points = 0;
    for (const Group& g : groups_) {
      *vectors += g.num_alpha();
      *points += static_cast<int>(g.points.size());
    }
  };
  long iteration = 0;
  Termination termination = Termination::kIterationLimit;
  long next_graph = options_.policy_graph_iteration;
  const auto deadline = deadline_;
  // The policy graph runs on a copy of the solver taken at the start of a pass (vectors,
  // points; the grids shared), on a thread of its own where there are two, while the trials
  // go on; its vectors are merged at the end of the pass. With an iteration limit the passes start at the trials of the schedule
  // and are merged at the next one (waiting if need be; on one thread the pass runs then),
  // so the result does not depend on the thread count or the machine's speed. Without one
  // (a time limit only) a pass is merged as soon as it is done and the next one starts; one
  // that the last pass's time would take past the limit gets a larger mass threshold in
  // proportion (fewer nodes), so that it ends in time instead of being cut short.
  struct PendingGraph {
    double min_mass = 0;
    double seconds = 0;  // the pass's time
    std::unique_ptr<Solver> copy;
    std::vector<long> serials;  // per group: the copy's vectors below these are the snapshot's
    std::thread thread;
    std::atomic<bool> done{false};
    std::exception_ptr error;
    std::atomic<bool> stop{false};
    ~PendingGraph() {  // not merged (an exception): stop it soon
      stop = true;
      if (thread.joinable()) thread.join();
    }
  };
  std::unique_ptr<PendingGraph> pending;
  // The graph's scan cache, handed from pass to pass: a pass's graph is mostly the last one's
  // (95% of the nodes at N=4), so its scans find their beliefs there and scan only the vectors
  // added since. Its entries are valid here too: a pass remembers scans only before it adds
  // vectors (so their serials are main's), and what main dropped since is handled as in any
  // hit.
  std::vector<CacheEntry> graph_cache;
  std::size_t graph_cache_writes = 0;
  double last_pass_seconds = 0;
  auto run_graph = [this, deadline](PendingGraph* graph) {
    const auto begin = Clock::now();
    try {
      graph->copy->EvaluatePolicyGraph(graph->min_mass, options_.policy_graph_max_nodes, deadline);
    } catch (...) {
      graph->error = std::current_exception();
    }
    graph->seconds = std::chrono::duration<double>(Clock::now() - begin).count();
    graph->done = true;
  };
  auto start_graph = [&] {
    pending = std::make_unique<PendingGraph>();
    const double mass = graph_quantized_ ? options_.policy_graph_controller_mass : options_.policy_graph_mass;
    pending->min_mass = mass;
    if (free_running) {
      const double left = options_.max_seconds - elapsed(), need = 1.25 * last_pass_seconds;
      if (need > left) pending->min_mass = std::min(1.0, mass * need / std::max(left, 1e-3));
    }
    std::vector<CacheEntry> cache;
    cache.swap(cache_);  // not copied: the copy gets a smaller one of its own
    pending->copy = std::make_unique<Solver>(*this);
    cache.swap(cache_);
    Solver& copy = *pending->copy;
    copy.options_.threads = concurrent ? 1 : options_.threads;
    copy.stop_ = &pending->stop;
    copy.phase_ = SolverPhase::kPolicyGraph;
    for (const Group& g : copy.groups_) pending->serials.push_back(g.next_serial);
    if (!cache_.empty()) {
      copy.cache_limit_ = std::min<std::size_t>(cache_limit_, std::size_t{1} << 18);
      if (graph_cache.empty()) {
        copy.ResetCache(4096);
      } else {
        copy.cache_.swap(graph_cache);
        copy.cache_mask_ = copy.cache_.size() - 1;
        copy.cache_writes_ = graph_cache_writes;
      }
    }
    if (concurrent) pending->thread = std::thread(run_graph, pending.get());
  };
  auto finish_graph = [&] {
    if (!pending) return;
    if (pending->thread.joinable()) {
      pending->thread.join();
    } else {
      run_graph(pending.get());
    }
    if (pending->error) std::rethrow_exception(pending->error);
    last_pass_seconds = pending->seconds;
    // Merged by serial numbers, in O(vectors): the snapshot's vectors the copy dropped
    // (dominated by what the graph added) go, the trials' vectors since the snapshot stay, the
    // graph's vectors come last with new serials.
    Solver& copy = *pending->copy;
    graph_cache.swap(copy.cache_);
    graph_cache_writes = copy.cache_writes_;
    for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
      Group& g = groups_[gi];
      const Group& c = copy.groups_[gi];
      const long snapshot = pending->serials[gi];
      int j = 0;
      KeepVectors(g, [&](int k) {
        const long serial = g.alpha_serial[k];
        if (serial >= snapshot) return true;
        while (j < c.num_alpha() && c.alpha_serial[j] < serial) ++j;
        return j < c.num_alpha() && c.alpha_serial[j] == serial;
      });
      const int first_added = static_cast<int>(
          std::lower_bound(c.alpha_serial.begin(), c.alpha_serial.end(), snapshot) - c.alpha_serial.begin());
      for (int k = first_added; k < c.num_alpha(); ++k) AppendVector(g, c.vec(k), c.alpha_action[k]);
    }
    pending.reset();
  };
  struct Node {
    int group;
    std::vector<double> belief;
  };
  // The bounds now, to the callback: after every trial, and where a grid or a graph pass
  // merged between trials or at the end moved them (so that the last report is the result's).
  auto report = [&] {
    if (!callback) return;
    SolverProgress progress;
    progress.iteration = iteration;
    progress.lower_bound = lower;
    progress.upper_bound = upper;
    progress.gap = relative(lower, upper);
    counts(&progress.num_vectors, &progress.num_belief_points);
    progress.num_relaxations_used = result.num_relaxations_used;
    progress.seconds = elapsed();
    callback(progress);
  };
  while (true) {
    if (!late_grids.indices.empty() && late_grids.done) {
      attach_late_grids();
      const double before = upper;
      upper = std::min(upper, Upper(groups_[root_group_], root_belief_.data()));
      if (upper < before) report();
    }
    if (relative(lower, upper) <= options_.target_gap) {
      termination = Termination::kConverged;
      break;
    }
    if (elapsed() >= options_.max_seconds || StopRequested()) {
      termination = Termination::kTimeLimit;
      break;
    }
    if (options_.max_iterations > 0 && iteration >= options_.max_iterations) {
      termination = Termination::kIterationLimit;
      break;
    }
    ++iteration;
    const double target_abs = options_.target_gap * std::max(std::abs(lower), std::abs(upper));
    const double epsilon = std::max(0.5 * target_abs, options_.trial_gap_fraction * (upper - lower));
    std::vector<Node> path{{root_group_, root_belief_}};
    double threshold = epsilon;
    for (int depth = 0; depth < options_.max_depth; ++depth) {
      Node& node = path.back();
      Backup backup = DoBackup(node.group, node.belief, options_.lower_backup_on_descent);
      const double lower_here = Update(node.group, node.belief, backup);
      const Group& g = groups_[node.group];
      double width = Upper(g, node.belief.data()) - lower_here;
      if (width <= threshold || elapsed() >= options_.max_seconds || StopRequested()) break;
      threshold /= gamma_;
      // The observation of largest weighted excess gap under the upper bound's action.
      // Every lower_trial_period-th trial follows the lower bound's greedy action (the policy
      // the solver returns) instead of the upper bound's, so that policy's beliefs get backed up.
      const bool lower_trial = options_.lower_trial_period > 0 && iteration % options_.lower_trial_period == 0;
      const bool by_lower = lower_trial && options_.lower_backup_on_descent && !backup.alpha.empty();
      const GroupAction& ga = g.actions[by_lower ? backup.lower_action : backup.upper_action];
      // A branch back to the same belief gains nothing from a deeper trial: its node's
      // backup already accounts for it. The lower bounds of the others in batches per group.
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
        if (p <= 1e-300 || (br.keeps_belief && options_.skip_self_loops)) continue;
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
      Node child{-1, {}};
      for (std::size_t c = 0; c < taus.size(); ++c) {
        const int next = next_group[c];
        double excess = (Upper(groups_[next], taus[c].data()) - lowers[c]) - probability[c] * threshold;
        if (excess > best_score) {
          best_score = excess;
          for (double& x : taus[c]) x /= probability[c];
          child = {next, std::move(taus[c])};
        }
      }
      if (child.group < 0) break;
      path.push_back(std::move(child));
    }
    for (auto it = path.rbegin(); it != path.rend(); ++it) {
      Backup backup = DoBackup(it->group, it->belief);
      Update(it->group, it->belief, backup);
    }
    if (options_.policy_graph_iteration > 0) {
      if (free_running) {
        if (pending && pending->done) finish_graph();
        if (!pending && iteration >= options_.policy_graph_iteration) start_graph();
      } else if (iteration >= next_graph) {
        finish_graph();
        start_graph();
        next_graph = std::max(next_graph + 1, static_cast<long>(std::ceil(static_cast<double>(next_graph) *
                                                                           options_.policy_graph_growth)));
      }
    }
    lower = std::max(lower, Lower(groups_[root_group_], root_belief_.data()));
    upper = std::min(upper, Upper(groups_[root_group_], root_belief_.data()));
    PruneUnused();
    report();
  }
  if (pending) {
    finish_graph();
    const double before = lower;
    lower = std::max(lower, Lower(groups_[root_group_], root_belief_.data()));
    if (termination != Termination::kConverged && relative(lower, upper) <= options_.target_gap) {
      termination = Termination::kConverged;
    }
    if (lower > before) report();
  }
  // The policy over the full state space: entries outside a vector's group get a value below
  // every other entry, so a belief inside one group always picks one of that group's vectors.
  double min_entry = 0;
  for (const Group& g : groups_) {
    for (double x : g.alpha) min_entry = std::min(min_entry, x);
  }
  const double fill = min_entry - std::max(1.0, std::abs(min_entry));
  result.policy.num_states = pomdp_.num_states();
  for (const Group& g : groups_) {
    for (int k = 0; k < g.num_alpha(); ++k) {
      AlphaVector v;
      v.action = g.alpha_action[k];
      v.values.assign(pomdp_.num_states(), groups_.size() > 1 ? fill : 0.0);
      for (int i = 0; i < g.size(); ++i) v.values[g.states[i]] = g.vec(k)[i];
      result.policy.vectors.push_back(std::move(v));
    }
  }
  result.termination = termination;
  result.lower_bound = lower;
  result.upper_bound = upper;
  result.gap = relative(lower, upper);
  counts(&result.num_vectors, &result.num_belief_points);
  result.iterations = iteration;
  result.seconds = elapsed();
  result.message = TerminationName(termination) + " after " + std::to_string(iteration) +
                   " trials: lower " + FormatDouble(lower) + ", upper " + FormatDouble(upper) +
                   ", relative gap " + FormatDouble(result.gap);
  return result;
}

}  // namespace onral::plan::solver_internal

namespace onral::plan {

void SolverOptions::Validate() const {
  if (!(target_gap >= 0)) throw std::invalid_argument("SolverOptions::target_gap must be >= 0");
  if (!(max_seconds > 0)) throw std::invalid_argument("SolverOptions::max_seconds must be > 0");
  if (max_iterations < 0) throw std::invalid_argument("SolverOptions::max_iterations must be >= 0");
  if (max_depth < 1) throw std::invalid_argument("SolverOptions::max_depth must be >= 1");
  if (!(trial_gap_fraction > 0 && trial_gap_fraction < 1)) {
    throw std::invalid_argument("SolverOptions::trial_gap_fraction must be in (0, 1)");
  }
  if (relaxation_grid_points < 2) throw std::invalid_argument("SolverOptions::relaxation_grid_points must be >= 2");
  if (pair_grid_points < 2 || triple_grid_points < 2 || quad_grid_points < 2) {
    throw std::invalid_argument("SolverOptions::pair_grid_points, triple_grid_points and quad_grid_points must be >= 2");
  }
  if (!(product_grid_range > 0)) throw std::invalid_argument("SolverOptions::product_grid_range must be > 0");
  if (lower_trial_period < 0) throw std::invalid_argument("SolverOptions::lower_trial_period must be >= 0");
  if (!(relaxation_seconds_fraction >= 0 && relaxation_seconds_fraction < 1)) {
    throw std::invalid_argument("SolverOptions::relaxation_seconds_fraction must be in [0, 1)");
  }
  if (!(large_grid_seconds_fraction >= 0 && large_grid_seconds_fraction < 1)) {
    throw std::invalid_argument("SolverOptions::large_grid_seconds_fraction must be in [0, 1)");
  }
  if (min_factored_dims < 1 || max_factored_dims < min_factored_dims) {
    throw std::invalid_argument("SolverOptions: need 1 <= min_factored_dims <= max_factored_dims");
  }
  if (policy_graph_iteration < 0) throw std::invalid_argument("SolverOptions::policy_graph_iteration must be >= 0");
  if (!(policy_graph_growth >= 1)) throw std::invalid_argument("SolverOptions::policy_graph_growth must be >= 1");
  if (!(policy_graph_mass > 0 && policy_graph_mass <= 1)) {
    throw std::invalid_argument("SolverOptions::policy_graph_mass must be in (0, 1]");
  }
  if (policy_graph_max_nodes < 1) throw std::invalid_argument("SolverOptions::policy_graph_max_nodes must be >= 1");
  if (controller_grid_points != 0 && (controller_grid_points < 3 || controller_grid_points % 2 == 0)) {
    throw std::invalid_argument("SolverOptions::controller_grid_points must be 0 or odd and >= 3");
  }
  if (!(controller_spacing > 0)) throw std::invalid_argument("SolverOptions::controller_spacing must be > 0");
  if (controller_min_dims < 1) throw std::invalid_argument("SolverOptions::controller_min_dims must be >= 1");
  if (!(controller_seconds_fraction > 0 && controller_seconds_fraction <= 1)) {
    throw std::invalid_argument("SolverOptions::controller_seconds_fraction must be in (0, 1]");
  }
  if (!(controller_export_mass > 0 && controller_export_mass <= 1)) {
    throw std::invalid_argument("SolverOptions::controller_export_mass must be in (0, 1]");
  }
  if (controller_max_vectors < 1) throw std::invalid_argument("SolverOptions::controller_max_vectors must be >= 1");
  if (!(policy_graph_lookahead_mass >= 0)) {
    throw std::invalid_argument("SolverOptions::policy_graph_lookahead_mass must be >= 0");
  }
  if (!(policy_graph_quantum >= 0 && policy_graph_quantum <= 10)) {
    throw std::invalid_argument("SolverOptions::policy_graph_quantum must be in [0, 10]");
  }
  if (!(policy_graph_controller_mass > 0 && policy_graph_controller_mass <= 1)) {
    throw std::invalid_argument("SolverOptions::policy_graph_controller_mass must be in (0, 1]");
  }
  if (threads < 0) throw std::invalid_argument("SolverOptions::threads must be >= 0");
  if (scan_cache_entries < 0) throw std::invalid_argument("SolverOptions::scan_cache_entries must be >= 0");
}

std::string SolverPhaseName(SolverPhase phase) {
  switch (phase) {
    case SolverPhase::kSetup: return "setup";
    case SolverPhase::kRelaxations: return "relaxations";
    case SolverPhase::kController: return "controller";
    case SolverPhase::kTrials: return "trials";
    case SolverPhase::kPolicyGraph: return "policy_graph";
  }
  return "unknown";
}

std::string TerminationName(Termination termination) {
  switch (termination) {
    case Termination::kConverged: return "converged";
    case Termination::kTimeLimit: return "time_limit";
    case Termination::kIterationLimit: return "iteration_limit";
  }
  return "unknown";
}

SolverResult SolvePomdp(const Pomdp& pomdp, const SolverOptions& options, const SolverCallback& callback) {
  options.Validate();
  if (!(pomdp.discount() < 1)) throw std::invalid_argument("SolvePomdp: discount must be < 1");
  solver_internal::Solver solver(pomdp, options);
  return solver.Run(callback);
}

}  // namespace onral::plan
