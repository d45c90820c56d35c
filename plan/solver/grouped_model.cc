#include "plan/solver/grouped_model.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include "common/check.h"

namespace onral::plan::solver_internal {
namespace {

// The root of x in a union-find forest, halving the path on the way.
int FindRoot(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

void BuildGroups(const Pomdp& pomdp, const SolverOptions& options,
                 const std::function<bool()>& is_late, GroupedModel* m) {
  const int S = pomdp.num_states(), A = pomdp.num_actions(), Z = pomdp.num_observations();
  std::vector<int> parent(S);
  std::iota(parent.begin(), parent.end(), 0);
  auto unite = [&](int a, int b) {
    a = FindRoot(parent, a);
    b = FindRoot(parent, b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  };
  if (!options.exploit_observable) {
    for (int s = 1; s < S; ++s) unite(0, s);
  }
  int first = -1;
  for (int s = 0; s < S; ++s) {
    if (pomdp.initial_belief()[s] > 0) {
      if (first < 0)
        first = s;
      else
        unite(first, s);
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
        if (meter.Due(static_cast<std::size_t>(Z) * members[r].size()) && is_late()) late = true;
        for (int z = 0; z < Z; ++z) {
          int target = -1;
          for (int s : members[r]) {
            for (const Transition& t : pomdp.transitions(a, s)) {
              if (t.probability > 0 && pomdp.observation_probability(a, t.state, z) > 0) {
                if (target < 0)
                  target = t.state;
                else
                  changed |= unite(target, t.state);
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
  m->group_of.assign(S, -1);
  m->local.assign(S, -1);
  std::vector<int> root_to_group(S, -1);
  for (int s = 0; s < S; ++s) {
    int r = FindRoot(parent, s);
    if (root_to_group[r] < 0) {
      root_to_group[r] = static_cast<int>(m->groups.size());
      m->groups.emplace_back();
    }
    Group& g = m->groups[root_to_group[r]];
    m->group_of[s] = root_to_group[r];
    m->local[s] = g.size();
    g.states.push_back(s);
  }
  for (Group& g : m->groups) g.lower.set_size(g.size());
  m->legal.assign(m->groups.size(), std::vector<char>(A, 0));
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (pomdp.legal(s, a)) m->legal[m->group_of[s]][a] = 1;
    }
  }
  m->root_group = m->group_of[first];
  m->root_belief.assign(m->groups[m->root_group].size(), 0.0);
  for (int s = 0; s < S; ++s) {
    if (pomdp.initial_belief()[s] > 0) m->root_belief[m->local[s]] = pomdp.initial_belief()[s];
  }
}

void BuildBranches(const Pomdp& pomdp, GroupedModel* m) {
  const int A = pomdp.num_actions(), Z = pomdp.num_observations();
  double max_abs = 0;
  for (int gi = 0; gi < static_cast<int>(m->groups.size()); ++gi) {
    Group& g = m->groups[gi];
    for (int a = 0; a < A; ++a) {
      if (!m->legal[gi][a]) continue;
      GroupAction ga;
      ga.action = a;
      for (int s : g.states) {
        ga.reward.push_back(pomdp.reward(s, a));
        max_abs = std::max(max_abs, std::abs(pomdp.reward(s, a)));
      }
      for (int z = 0; z < Z; ++z) {
        Branch br;
        br.observation = z;
        br.next_group = -1;
        for (int i = 0; i < g.size(); ++i) {
          for (const Transition& t : pomdp.transitions(a, g.states[i])) {
            double p = t.probability * pomdp.observation_probability(a, t.state, z);
            if (p <= 0) continue;
            if (br.next_group < 0) br.next_group = m->group_of[t.state];
            ONRAL_CHECK(br.next_group == m->group_of[t.state]);
            br.entries.push_back({i, m->local[t.state], p});
          }
        }
        if (br.entries.empty()) continue;
        // The same group, every state to itself with one likelihood: tau(b, a, z) = b.
        if (br.next_group == gi && static_cast<int>(br.entries.size()) == g.size()) {
          std::vector<char> seen(g.size(), 0);
          br.keeps_belief = true;
          for (const Entry& e : br.entries) {
            if (e.from != e.to || seen[e.from] || std::abs(e.p - br.entries[0].p) > 1e-12)
              br.keeps_belief = false;
            seen[e.from] = 1;
          }
        }
        ga.branches.push_back(std::move(br));
      }
      g.actions.push_back(std::move(ga));
    }
    ONRAL_CHECK(!g.actions.empty());
  }
  m->scale = std::max(1.0, max_abs / (1 - pomdp.discount()));
}

// A group is factored when its size is 2^N and every branch into it comes from a factored
// group of the same size, keeps the local state (y static) and has a likelihood over y that
// is a product of per-bit factors (O = prod_i Theta_i); the initial belief, if in it, is a
// product too. Then every reachable belief in it is a product of per-bit marginals.
void DetectFactored(const SolverOptions& options, const std::function<bool()>& is_late,
                    GroupedModel* m) {
  if (!options.tuning.factored_upper_bound && options.relaxations.empty()) return;
  const int num_groups = static_cast<int>(m->groups.size());
  std::vector<int> dims(num_groups, -1);
  for (int gi = 0; gi < num_groups; ++gi) {
    const int n = m->groups[gi].size();
    if (n < 2 || (n & (n - 1)) != 0) continue;
    int d = 0;
    while ((1 << d) < n) ++d;
    if (d <= options.tuning.max_factored_dims) dims[gi] = d;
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
  std::vector<int> stack{m->root_group};
  reachable[m->root_group] = 1;
  while (!stack.empty()) {
    const int gi = stack.back();
    stack.pop_back();
    for (const GroupAction& ga : m->groups[gi].actions) {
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
    if (meter.Due(num_groups) && is_late()) return;
    if (dims[m->root_group] >= 0 && !rank_one(m->root_belief, dims[m->root_group])) {
      dims[m->root_group] = -1;
      changed = true;
    }
    for (int gi = 0; gi < num_groups; ++gi) {
      if (!reachable[gi]) continue;
      if (meter.Due(m->groups[gi].actions.size() * m->groups[gi].size()) && is_late()) return;
      for (const GroupAction& ga : m->groups[gi].actions) {
        for (const Branch& br : ga.branches) {
          const int next = br.next_group;
          if (dims[next] < 0) continue;
          bool ok = dims[gi] == dims[next];
          std::vector<double> l(m->groups[next].size(), 0.0);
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
  m->factored_dims = dims;
}

}  // namespace

GroupedModel BuildGroupedModel(const Pomdp& pomdp, const SolverOptions& options,
                               const std::function<bool()>& late) {
  GroupedModel model;
  BuildGroups(pomdp, options, late, &model);
  BuildBranches(pomdp, &model);
  DetectFactored(options, late, &model);
  return model;
}

}  // namespace onral::plan::solver_internal
