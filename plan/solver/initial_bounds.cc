// The bounds before any trial: blind policies below, the fast informed bound above.
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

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
        for (const Transition& t : pomdp_.transitions(a, s))
          q += gamma_ * t.probability * v[t.state];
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
  WorkMeter meter;
  bool late = false;
  const std::vector<double> v = MdpUpperBound(&meter, &late);
  const std::vector<std::vector<std::vector<double>>> q = FastInformedBound(v, &meter, &late);
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    std::vector<double> corner(g.size(), -std::numeric_limits<double>::infinity());
    for (const auto& qa : q[gi]) {
      for (int i = 0; i < g.size(); ++i) corner[i] = std::max(corner[i], qa[i]);
    }
    bool factored = false;
    if (!factored_dims_.empty() && factored_dims_[gi] >= 0) {
      factored = options_.tuning.factored_upper_bound &&
                 factored_dims_[gi] >= options_.tuning.min_factored_dims;
      g.marginals.assign(factored_dims_[gi], 0.0);
      odds_.resize(std::max(odds_.size(), 4 * g.marginals.size()));
    }
    g.upper.Init(std::move(corner), factored ? factored_dims_[gi] : -1);
  }
}

// The MDP's value by value iteration from above: each iterate is an upper bound (so the
// deadline may end it, between sweeps or within one: `next` is then dropped; *late set).
std::vector<double> Solver::MdpUpperBound(WorkMeter* meter, bool* late) const {
  const int S = pomdp_.num_states(), A = pomdp_.num_actions();
  const double tolerance = 1e-10 * scale_;
  double max_reward = -std::numeric_limits<double>::infinity();
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (GroupLegal(s, a)) max_reward = std::max(max_reward, pomdp_.reward(s, a));
    }
  }
  const std::vector<char> absorbing = AbsorbingStates();
  std::vector<double> v(S), next(S);
  for (int s = 0; s < S; ++s) v[s] = absorbing[s] ? 0.0 : max_reward / (1 - gamma_);
  for (int iteration = 0; iteration < 100000 && !*late; ++iteration) {
    double change = 0;
    for (int s = 0; s < S && !*late; ++s) {
      *late = meter->Due(A) && Late(deadline_);
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < A; ++a) {
        if (!GroupLegal(s, a)) continue;
        double q = pomdp_.reward(s, a);
        for (const Transition& t : pomdp_.transitions(a, s))
          q += gamma_ * t.probability * v[t.state];
        best = std::max(best, q);
      }
      next[s] = absorbing[s] ? 0.0 : best;
      change = std::max(change, std::abs(next[s] - v[s]));
    }
    if (*late) break;
    v.swap(next);
    if (change < tolerance) break;
  }
  return v;
}

// The fast informed bound per group and action ([group][action index][local state]), started
// from the MDP bound v (so it only decreases).
std::vector<std::vector<std::vector<double>>> Solver::FastInformedBound(
    const std::vector<double>& v, WorkMeter* meter, bool* late) const {
  const double tolerance = 1e-10 * scale_;
  std::vector<std::vector<std::vector<double>>> q(groups_.size());  // [g][action idx][local]
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    const Group& g = groups_[gi];
    q[gi].assign(g.actions.size(), std::vector<double>(g.size()));
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (int i = 0; i < g.size(); ++i) {
        int s = g.states[i], a = g.actions[k].action;
        double value = pomdp_.reward(s, a);
        for (const Transition& t : pomdp_.transitions(a, s))
          value += gamma_ * t.probability * v[t.state];
        q[gi][k][i] = value;
      }
    }
  }
  // Each sweep's values are upper bounds entry by entry (the min with the last ones), so a
  // sweep the deadline cuts short keeps what it updated.
  const auto deadline = std::min<Clock::time_point>(
      deadline_, Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(0.2 * options_.max_seconds)));
  for (int iteration = 0; iteration < 100000 && !*late && !Late(deadline); ++iteration) {
    double change = 0;
    auto updated = q;
    for (std::size_t gi = 0; gi < groups_.size() && !*late; ++gi) {
      const Group& g = groups_[gi];
      for (std::size_t k = 0; k < g.actions.size() && !*late; ++k) {
        const GroupAction& ga = g.actions[k];
        std::size_t work = 0;
        for (const Branch& br : ga.branches)
          work += q[br.next_group].size() * (br.entries.size() + g.size());
        if (meter->Due(work) && Late(deadline)) {
          *late = true;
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
  return q;
}

}  // namespace onral::plan::solver_internal
