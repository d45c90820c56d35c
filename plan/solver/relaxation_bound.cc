// The decomposition upper bound: relaxations checked against the model (the proof beside the
// checks), their grids computed (grid_bounds.h) and attached to the product groups.
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

namespace {
constexpr double kTolerance = 1e-9;  // the checks' equalities, on probabilities
}  // namespace

void MapAxesToBits(int dims, SubsetTerm* term) {
  int k = 0;
  while ((1 << k) < term->size) ++k;
  term->axis_bit.assign(k, -1);
  term->axis_flip.assign(k, 0);
  const int n = static_cast<int>(term->local.size());
  for (int d = 0; d < k; ++d) {
    for (int i = 0; i < dims && term->axis_bit[d] < 0; ++i) {
      for (int flip = 0; flip < 2 && term->axis_bit[d] < 0; ++flip) {
        bool same = true;
        for (int y = 0; y < n && same; ++y)
          same = ((term->local[y] >> d) & 1) == (((y >> i) & 1) ^ flip);
        if (same) {
          term->axis_bit[d] = i;
          term->axis_flip[d] = static_cast<char>(flip);
        }
      }
    }
    if (term->axis_bit[d] < 0) return;
  }
  term->by_bits = true;
}

// The decomposition upper bound. Let G be a product group (states {0,1}^N, y static, every
// reachable belief a product of its N marginals) and R_i = relaxation i with state map m,
// action map m_A and observation map m_Z. PrepareRelaxation() checks, for every legal (s, a):
// (1) m_A(a) is legal in m(s) and R(s, a) <= R_i(m(s), m_A(a)); (2) T and O project exactly:
// sum over s' with m(s') = t of T(s, a, s') = T_i(m(s), m_A(a), t), and the same for O over the
// observations with m_Z(z) = z'; (3) in G, m(s) is a one-to-one function of the bits K of the
// local state (one bit or two), into one group of R_i, and every branch (a, z) out of G, with
// likelihood l_z(y), satisfies l_z(y) q(y') = l_z(y') q(y) for y' differing from y in bits of
// K only, where q(y) = P_i(m_Z(z) | m(s_y), m_A(a)): so l_z(y) = q(y_K) h_z(y_-K), the rest of
// the observation is independent of y_K given z'; (4) branches out of G lead into product
// groups or singletons, and singletons only into singletons. Claim: V(b) <= V_i(b_K) for every
// product belief b in G. Proof: take any policy pi of the model. In R_i, run the randomised
// policy that keeps b_-K (the other marginals, independent of y_K since b is a product), and
// at each step samples the rest of the observation from h_z(y_-K) given z' (by (3) a law
// independent of y_K), updates b_-K, and acts as pi on the joint history, mapped by m_A. By
// (2) and (3), the law of (m(s_t), m_A(a_t), m_Z(z_t)) is the same in both processes
// (induction over t: the joint belief stays b_K(t) x b_-K(t), and the projected transition
// and observation laws match), so by (1) pi's value in the model is at most the randomised
// policy's value in R_i, which is at most V_i(b_K). Hence V(b) <= min_i V_i(b_K(i)) <=
// min_i U_i, U_i the grid bounds below; the bound is homogeneous of degree 1, as the
// sawtooth is, for unnormalised b.
// On-RAL: report_r pays +300 iff all N bits are right, so at most report_{r_K}'s reward in
// R_i; the costs are the same behaviors'.
bool Solver::PrepareRelaxation(int index, int remaining, Clock::time_point deadline,
                               Clock::time_point large_deadline, RelaxationTerms* out, bool defer,
                               bool* deferred, const std::atomic<bool>* cancel) {
  const AttributeRelaxation& r = options_.relaxations[index];
  if (!MapsFit(r)) return false;
  const Pomdp& q = *r.pomdp;
  // One bit: a 1-D grid bound of `sub`; two or three: a product grid.
  SolverOptions sub_options;  // product groups detected: the product grids need them
  sub_options.max_seconds = options_.max_seconds;
  sub_options.tuning.tensor_grid_backups = options_.tuning.tensor_grid_backups;
  Solver sub(q, sub_options, stop_state_, SolverPhase::kRelaxations);
  int largest = 0;
  for (const Group& g : sub.groups_) largest = std::max(largest, g.size());
  const bool single = largest <= 2;
  int grid_dims = 1;
  while ((2 << grid_dims) <= largest) ++grid_dims;
  if (largest != 1 << grid_dims || grid_dims > kMaxGridDims) return false;
  // The model's own grid (all of its bits) and grids of 4 bits: all of their own time (on a
  // thread of their own where there are several).
  const bool whole = grid_dims >= 2 &&
                     grid_dims == *std::max_element(factored_dims_.begin(), factored_dims_.end());
  if (grid_dims == 4 || whole) {
    if (defer) {
      *deferred = true;
      return false;
    }
    deadline = large_deadline;
    remaining = 1;
  }
  sub.stop_ = cancel;
  sub.grid_tolerance_ = grid_tolerance_;
  if (!ProjectsExactly(r, sub, deadline)) return false;
  if (!ProjectsGroups(index, r, sub, single, largest, out)) return false;
  sub.InitUpper();  // the grids start from its corners
  const GridModel grid_model{sub.groups_,
                             sub.factored_dims_,
                             sub.gamma_,
                             sub.scale_,
                             sub.options_.tuning.tensor_grid_backups,
                             sub.grid_tolerance_,
                             [&sub](Clock::time_point d) { return sub.Late(d); }};
  if (single) {
    SolveGrid(grid_model, options_.tuning.relaxation_grid_points, deadline, &(*grids_)[index]);
  } else {
    // Its share of the time left for relaxations (each iterate of the grid is valid).
    const auto left = deadline - Clock::now();
    const auto share = Clock::now() + left / std::max(1, remaining);
    const int points = grid_dims == 2   ? options_.tuning.pair_grid_points
                       : grid_dims == 3 ? options_.tuning.triple_grid_points
                                        : options_.tuning.quad_grid_points;
    if (!SolveProductGrid(grid_model, grid_dims, points, options_.tuning.product_grid_range, share,
                          &(*product_grids_)[index])) {
      return false;
    }
  }
  return true;
}

// The maps' sizes and ranges, and the same discount.
bool Solver::MapsFit(const AttributeRelaxation& r) const {
  if (!r.pomdp) return false;
  const Pomdp& q = *r.pomdp;
  const int S = pomdp_.num_states(), A = pomdp_.num_actions(), Z = pomdp_.num_observations();
  if (static_cast<int>(r.state_map.size()) != S || static_cast<int>(r.action_map.size()) != A ||
      static_cast<int>(r.observation_map.size()) != Z || q.discount() != gamma_) {
    return false;
  }
  for (int t : r.state_map) {
    if (t < 0 || t >= q.num_states()) return false;
  }
  for (int b : r.action_map) {
    if (b < 0 || b >= q.num_actions()) return false;
  }
  for (int z : r.observation_map) {
    if (z < 0 || z >= q.num_observations()) return false;
  }
  return true;
}

// Checks (1) and (2) for every legal (s, a); out of time during the checks: false (not used).
bool Solver::ProjectsExactly(const AttributeRelaxation& r, const Solver& sub,
                             Clock::time_point deadline) const {
  const Pomdp& q = *r.pomdp;
  const int S = pomdp_.num_states(), A = pomdp_.num_actions(), Z = pomdp_.num_observations();
  const double reward_tolerance = 1e-9 * scale_;
  std::vector<double> projection(std::max(q.num_states(), q.num_observations()), 0.0);
  WorkMeter meter;
  for (int s = 0; s < S; ++s) {
    const int t = r.state_map[s];
    for (int a = 0; a < A; ++a) {
      if (meter.Due(projection.size() * (1 + pomdp_.transitions(a, s).size())) &&
          sub.Late(deadline))
        return false;
      if (!GroupLegal(s, a)) continue;
      const int b = r.action_map[a];
      if (!sub.GroupLegal(t, b) || pomdp_.reward(s, a) > q.reward(t, b) + reward_tolerance)
        return false;
      for (const Transition& tr : pomdp_.transitions(a, s))
        projection[r.state_map[tr.state]] += tr.probability;
      for (const Transition& tr : q.transitions(b, t)) projection[tr.state] -= tr.probability;
      for (double& x : projection) {
        if (std::abs(x) > kTolerance) return false;
        x = 0;
      }
      for (const Transition& tr : pomdp_.transitions(a, s)) {
        for (int z = 0; z < Z; ++z)
          projection[r.observation_map[z]] += pomdp_.observation_probability(a, tr.state, z);
        const int u = r.state_map[tr.state];
        for (int z = 0; z < q.num_observations(); ++z)
          projection[z] -= q.observation_probability(b, u, z);
        for (double& x : projection) {
          if (std::abs(x) > kTolerance) return false;
          x = 0;
        }
      }
    }
  }
  return true;
}

// Checks (3) and (4), and the terms the product groups get: per product group the bits K the
// state map depends on, mapped one to one into a relaxation group of `largest` states.
bool Solver::ProjectsGroups(int index, const AttributeRelaxation& r, const Solver& sub, bool single,
                            int largest, RelaxationTerms* out) const {
  const Pomdp& q = *r.pomdp;
  std::vector<DecompositionTerm>& terms = out->terms;
  std::vector<SubsetTerm>& subset_terms = out->subset_terms;
  std::vector<char>& has_term = out->has_term;
  terms.assign(groups_.size(), {});
  subset_terms.assign(groups_.size(), {});
  has_term.assign(groups_.size(), 0);
  out->single = single;
  std::vector<int> singletons;  // reached from product groups
  std::vector<char> seen(groups_.size(), 0);
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    const Group& g = groups_[gi];
    if (factored_dims_[gi] < 0) continue;
    const int dims = factored_dims_[gi];
    // K (as a mask): the bits the state map depends on; the map must be a one-to-one function
    // of y & K into one group of the relaxation, of 2^|K| states.
    const int t0 = r.state_map[g.states[0]];
    int mask = 0;
    for (int bit = 0; bit < dims; ++bit) {
      if (r.state_map[g.states[1 << bit]] != t0) mask |= 1 << bit;
    }
    if (mask == 0) return false;
    const int target_group = sub.group_of_[t0];
    std::vector<int> local(g.size());
    std::vector<int> owner(sub.groups_[target_group].size(), -1);
    int count = 0;
    for (int y = 0; y < g.size(); ++y) {
      const int t = r.state_map[g.states[y]];
      if (t != r.state_map[g.states[y & mask]] || sub.group_of_[t] != target_group) return false;
      local[y] = sub.local_[t];
      if (owner[local[y]] < 0) {
        owner[local[y]] = y & mask;
        ++count;
      } else if (owner[local[y]] != (y & mask)) {
        return false;
      }
    }
    if (count != sub.groups_[target_group].size() || count != largest) {
      return false;
    }
    if (single) {
      int bit = 0;
      while (!((mask >> bit) & 1)) ++bit;
      terms[gi] = {index, bit, target_group, sub.local_[r.state_map[g.states[0]]],
                   sub.local_[r.state_map[g.states[1 << bit]]]};
    } else {
      subset_terms[gi] = {index, target_group, count, local, false, {}, {}};
      MapAxesToBits(dims, &subset_terms[gi]);
    }
    has_term[gi] = 1;
    std::vector<double> l(g.size()), p(g.size());
    for (const GroupAction& ga : g.actions) {
      const int b = r.action_map[ga.action];
      for (const Branch& br : ga.branches) {
        const int next = br.next_group;
        if (factored_dims_[next] < 0) {
          if (groups_[next].size() != 1) return false;
          if (!seen[next]) singletons.push_back(next);
          seen[next] = 1;
        }
        std::fill(l.begin(), l.end(), 0.0);
        for (const Entry& e : br.entries) l[e.from] += e.p;
        const int z = r.observation_map[br.observation];
        for (int y = 0; y < g.size(); ++y) {
          p[y] = 0;
          for (const Transition& tr : q.transitions(b, r.state_map[g.states[y]])) {
            p[y] += tr.probability * q.observation_probability(b, tr.state, z);
          }
        }
        // (3): within each fiber (same bits outside K) l is proportional to q.
        for (int y = 0; y < g.size(); ++y) {
          for (int v = (y & mask); v > 0; v = (v - 1) & mask) {
            const int other = (y & ~mask) | ((y & mask) ^ v);
            if (std::abs(l[y] * p[other] - l[other] * p[y]) > kTolerance) return false;
          }
        }
      }
    }
  }
  while (!singletons.empty()) {
    const int gi = singletons.back();
    singletons.pop_back();
    for (const GroupAction& ga : groups_[gi].actions) {
      for (const Branch& br : ga.branches) {
        if (groups_[br.next_group].size() != 1) return false;
        if (!seen[br.next_group]) singletons.push_back(br.next_group);
        seen[br.next_group] = 1;
      }
    }
  }
  return true;
}

void Solver::AttachRelaxation(RelaxationTerms& prepared) {
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    if (!prepared.has_term[gi]) continue;
    if (prepared.single) {
      groups_[gi].decomposition.push_back(prepared.terms[gi]);
    } else {
      groups_[gi].subsets.push_back(std::move(prepared.subset_terms[gi]));
    }
  }
}

// Side by side (each grid is the same whichever thread computes it), the largest models first
// where there are several threads (a 4-D grid takes longer than all the others together),
// attached in order. Under a time limit only, on two threads or more, the grids of 4 bits and
// the model's own are computed on a thread of their own while the trials start with the
// others, and attached when done: an easy model does not wait for them. With an iteration
// limit every grid comes first, so that the result does not depend on the machine's speed.
void Solver::PrepareRelaxations(RunState* run) {
  phase_ = SolverPhase::kRelaxations;
  grids_->resize(options_.relaxations.size());
  product_grids_->resize(options_.relaxations.size());
  const auto relaxation_deadline =
      start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                   options_.tuning.relaxation_seconds_fraction * options_.max_seconds));
  if (options_.max_iterations == 0) grid_tolerance_ = kTimeLimitedGridTolerance;
  const bool background_grids = run->free_running;
  if (factored_dims_.empty()) return;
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
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return states(a) > states(b); });
  }
  const auto large_deadline =
      std::max(relaxation_deadline,
               start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                            options_.tuning.large_grid_seconds_fraction * options_.max_seconds)));
  std::vector<char> deferred(count, 0);
  RunParallel(count, parallel, [&](std::size_t position) {
    const std::size_t k = order[position];
    const int remaining = static_cast<int>((count - position + parallel - 1) / parallel);
    bool later = false;
    ok[k] = PrepareRelaxation(static_cast<int>(k), remaining, relaxation_deadline, large_deadline,
                              &prepared[k], background_grids, &later);
    deferred[k] = later;
  });
  LateGrids& late = run->late_grids;
  for (std::size_t k = 0; k < count; ++k) {
    if (deferred[k]) late.indices.push_back(static_cast<int>(k));
    if (!ok[k]) continue;
    AttachRelaxation(prepared[k]);
    ++run->result.num_relaxations_used;
  }
  if (late.indices.empty()) return;
  late.prepared.resize(late.indices.size());
  late.ok.assign(late.indices.size(), 0);
  late.pass.Start(
      [this, &late, large_deadline](const std::atomic<bool>& stop) {
        for (std::size_t j = 0; j < late.indices.size() && !stop; ++j) {
          late.ok[j] = PrepareRelaxation(late.indices[j], 1, large_deadline, large_deadline,
                                         &late.prepared[j], false, nullptr, &stop);
        }
      },
      true);
}

// The grids computed beside the trials, attached once they are done (the upper bound only
// tightens: each is a valid bound of its own).
void Solver::AttachLateGrids(RunState* run) {
  LateGrids& late = run->late_grids;
  late.pass.Finish();
  for (std::size_t j = 0; j < late.indices.size(); ++j) {
    if (!late.ok[j]) continue;
    AttachRelaxation(late.prepared[j]);
    ++run->result.num_relaxations_used;
  }
  late.indices.clear();
  const double before = run->upper;
  run->upper = std::min(run->upper, Upper(groups_[root_group_], root_belief_.data()));
  if (run->upper < before) Report(*run);
}

}  // namespace onral::plan::solver_internal
