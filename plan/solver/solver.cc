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
#include "common/parallel.h"
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

int FindRoot(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}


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
  for (Group& g : groups_) g.lower.set_size(g.size());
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

// Drops the sawtooth points that no bound evaluation used since the last prune; the root's
// bound may rise, but the reported one never does. Alpha vectors go only when pointwise
// dominated (VectorStore::Add()): a vector that no backup chose lately may still be the plan behind
// the root's, and dropping such vectors left the returned greedy policy below its own lower
// bound (Solver.PrunedVectorsKeepThePolicyWorthItsBound).
void Solver::PruneUnused() {
  for (Group& g : groups_) g.upper.PruneUnused();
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
    std::size_t entries = 0;  // VectorStore::Add()'s dominance tests: one pass over the vectors
    for (const Group& g : groups_) entries += g.lower.num_entries();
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
      g.lower.Add(local, a);
    }
  }
  // A group still without a vector (cut short): `worst`, below any plan's value, under one of
  // its actions, so that every group has a lower bound.
  for (Group& g : groups_) {
    if (g.lower.count() > 0) continue;
    std::vector<double> local(g.size());
    for (int i = 0; i < g.size(); ++i) local[i] = absorbing[g.states[i]] ? 0.0 : worst;
    g.lower.Add(local, g.actions[0].action);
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
    std::vector<double> corner(g.size(), -std::numeric_limits<double>::infinity());
    for (const auto& qa : q[gi]) {
      for (int i = 0; i < g.size(); ++i) corner[i] = std::max(corner[i], qa[i]);
    }
    bool factored = false;
    if (!factored_dims_.empty() && factored_dims_[gi] >= 0) {
      factored = options_.factored_upper_bound && factored_dims_[gi] >= options_.min_factored_dims;
      g.marginals.assign(factored_dims_[gi], 0.0);
      odds_.resize(std::max(odds_.size(), 4 * g.marginals.size()));
    }
    g.upper.Init(std::move(corner), factored ? factored_dims_[gi] : -1);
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
    for (const Branch& br : ga.branches) work += groups_[br.next_group].lower.num_entries();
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
      const double* w = groups_[br.next_group].lower.vec(branch_best_[d]);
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
    g.lower.Add(backup.alpha, backup.alpha_action, true);  // it beats every vector at b
    lower = backup.lower;  // what a scan now gives: the other vectors are below it at b
  }
  if (backup.upper < Upper(g, b.data()) - eps) g.upper.Improve(b, backup.upper);
  return lower;
}

// The solve: initial bounds, the relaxations' grids and the controller first, then trials
// until the gap, the time or the trial limit ends them, with policy graph passes and the
// large grids beside them; then the policy and the result.
SolverResult Solver::Run(const SolverCallback& callback) {
  if (options_.scan_cache_entries > 0) cache_ = ScanCache(static_cast<std::size_t>(options_.scan_cache_entries));
  InitLower();
  InitUpper();
  RunState run;
  run.callback = &callback;
  run.concurrent = ParallelThreads(2, options_.threads) >= 2;
  run.free_running = run.concurrent && options_.max_iterations == 0;
  PrepareRelaxations(&run);
  if (options_.controller_grid_points > 0) RunController(&run);
  phase_ = SolverPhase::kTrials;
  CountGroups(&run.result);
  run.lower = Lower(groups_[root_group_], root_belief_.data());
  run.upper = Upper(groups_[root_group_], root_belief_.data());
  run.next_graph = options_.policy_graph_iteration;
  while (true) {
    if (!run.late_grids.indices.empty() && run.late_grids.pass.done()) AttachLateGrids(&run);
    if (Ends(&run)) break;
    ++run.iteration;
    RunTrial(run.iteration, run.lower, run.upper);
    if (options_.policy_graph_iteration > 0) ScheduleGraphPass(&run);
    run.lower = std::max(run.lower, Lower(groups_[root_group_], root_belief_.data()));
    run.upper = std::min(run.upper, Upper(groups_[root_group_], root_belief_.data()));
    PruneUnused();
    Report(run);
  }
  if (run.graph) MergeLastGraphPass(&run);
  return Result(&run);
}

double Solver::Elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

void Solver::RunController(RunState* run) {
  phase_ = SolverPhase::kController;
  run->result.controller_vectors = ControllerLowerBound(std::min<Clock::time_point>(
      deadline_, Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                    options_.controller_seconds_fraction * options_.max_seconds))));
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
                   " trials: lower " + FormatDouble(run->lower) + ", upper " + FormatDouble(run->upper) +
                   ", relative gap " + FormatDouble(result.gap);
  return std::move(result);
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
