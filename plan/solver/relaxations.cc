// The decomposition upper bound: relaxations checked against the model, their 1-D to 4-D grids.
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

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
        for (int y = 0; y < n && same; ++y) same = ((term->local[y] >> d) & 1) == (((y >> i) & 1) ^ flip);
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
bool Solver::PrepareRelaxation(int index, int remaining, Clock::time_point deadline, Clock::time_point large_deadline,
                               RelaxationTerms* out, bool defer, bool* deferred, const std::atomic<bool>* cancel) {
  const AttributeRelaxation& r = options_.relaxations[index];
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
  // One bit: a 1-D grid bound of `sub`; two or three: a product grid.
  SolverOptions sub_options;  // product groups detected: the product grids need them
  sub_options.max_seconds = options_.max_seconds;
  sub_options.tensor_grid_backups = options_.tensor_grid_backups;
  Solver sub(q, sub_options, stop_state_, SolverPhase::kRelaxations);
  int largest = 0;
  for (const Group& g : sub.groups_) largest = std::max(largest, g.size());
  const bool single = largest <= 2;
  int grid_dims = 1;
  while ((2 << grid_dims) <= largest) ++grid_dims;
  if (largest != 1 << grid_dims || grid_dims > kMaxGridDims) return false;
  // The model's own grid (all of its bits) and grids of 4 bits: all of their own time (on a
  // thread of their own where there are several).
  const bool whole = grid_dims >= 2 && grid_dims == *std::max_element(factored_dims_.begin(), factored_dims_.end());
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
  constexpr double kTolerance = 1e-9;
  const double reward_tolerance = 1e-9 * scale_;
  std::vector<double> projection(std::max(q.num_states(), q.num_observations()), 0.0);
  WorkMeter meter;  // out of time during the checks: not used
  for (int s = 0; s < S; ++s) {
    const int t = r.state_map[s];
    for (int a = 0; a < A; ++a) {
      if (meter.Due(projection.size() * (1 + pomdp_.transitions(a, s).size())) && sub.Late(deadline)) return false;
      if (!GroupLegal(s, a)) continue;
      const int b = r.action_map[a];
      if (!sub.GroupLegal(t, b) || pomdp_.reward(s, a) > q.reward(t, b) + reward_tolerance) return false;
      for (const Transition& tr : pomdp_.transitions(a, s)) projection[r.state_map[tr.state]] += tr.probability;
      for (const Transition& tr : q.transitions(b, t)) projection[tr.state] -= tr.probability;
      for (double& x : projection) {
        if (std::abs(x) > kTolerance) return false;
        x = 0;
      }
      for (const Transition& tr : pomdp_.transitions(a, s)) {
        for (int z = 0; z < Z; ++z) projection[r.observation_map[z]] += pomdp_.observation_probability(a, tr.state, z);
        const int u = r.state_map[tr.state];
        for (int z = 0; z < q.num_observations(); ++z) projection[z] -= q.observation_probability(b, u, z);
        for (double& x : projection) {
          if (std::abs(x) > kTolerance) return false;
          x = 0;
        }
      }
    }
  }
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
  sub.InitUpper();  // the grids start from its corners
  if (single) {
    SolveGrid(sub, options_.relaxation_grid_points, deadline, &(*grids_)[index]);
  } else {
    // Its share of the time left for relaxations (each iterate of the grid is valid).
    const auto left = deadline - Clock::now();
    const auto share = Clock::now() + left / std::max(1, remaining);
    const int points = grid_dims == 2   ? options_.pair_grid_points
                       : grid_dims == 3 ? options_.triple_grid_points
                                        : options_.quad_grid_points;
    if (!SolveProductGrid(sub, grid_dims, points, options_.product_grid_range, share, &(*product_grids_)[index])) {
      return false;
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

// The product grid by value iteration, as SolveGrid(): from the chord of the fast informed
// bound's corners (valid: V is convex), each value the min of itself and its backup; vertex
// by vertex (Gauss-Seidel) or, with tensor_grid_backups, all vertices of a group at once
// (TensorSweeps()). Every vertex is a product belief and every branch into a product group
// multiplies it by a rank-one likelihood c prod_d f_d(y_d) (DetectFactored() checked it), so
// a vertex's successor is the product of per-axis updates: tabulated once per (branch, axis,
// grid index).
bool Solver::SolveProductGrid(Solver& sub, int dims, int points, double range, Clock::time_point deadline,
                              ProductGrid* grid) {
  const int num_groups = static_cast<int>(sub.groups_.size()), n = 1 << dims;
  for (int gi = 0; gi < num_groups; ++gi) {
    const int size = sub.groups_[gi].size();
    if (size != 1 && !(size == n && !sub.factored_dims_.empty() && sub.factored_dims_[gi] == dims)) return false;
  }
  // A grid half as fine first: its bound at the vertices starts this one near its values (fewer
  // sweeps than from the chord of the corners).
  // Out of time: the coarse grid as it is (valid), or none at all (false: not used).
  ProductGrid coarse;
  const bool have_coarse = sub.options_.tensor_grid_backups && points >= 2 * kMinCoarseGridPoints &&
                           SolveProductGrid(sub, dims, points / 2, range, deadline, &coarse);
  if (sub.Late(deadline)) {
    if (!have_coarse) return false;
    *grid = std::move(coarse);
    return true;
  }
  GridBound& axis = grid->axis;
  axis.SetAxis(points, range);
  const int side = points + 2;
  grid->dims = dims;
  grid->side = side;
  grid->stride.assign(dims, 1);
  for (int d = 1; d < dims; ++d) grid->stride[d] = grid->stride[d - 1] * side;
  const int vertices = grid->stride[dims - 1] * side;
  const std::vector<double>& prob = axis.probability;
  // Vertex v: index j_d = (v / stride_d) % side per axis; its product belief.
  auto vertex_belief = [&](int v, double* b, int* j) {
    for (int d = 0; d < dims; ++d) j[d] = (v / grid->stride[d]) % side;
    for (int y = 0; y < n; ++y) {
      double x = 1;
      for (int d = 0; d < dims; ++d) x *= ((y >> d) & 1) ? prob[j[d]] : 1 - prob[j[d]];
      b[y] = x;
    }
  };
  std::vector<double> b(n), scratch;
  int jv[kMaxGridDims];
  grid->values.assign(num_groups, {});
  for (int gi = 0; gi < num_groups; ++gi) {
    const Group& g = sub.groups_[gi];
    auto& v = grid->values[gi];
    if (g.size() == 1) {
      v = {g.upper.corner()[0]};
      continue;
    }
    MultilinearOnGrid(g.upper.corner(), prob, dims, &v, &scratch);
    if (have_coarse) {
      const std::vector<double> start = InterpolateOnGrid(coarse, gi, prob);
      for (int k = 0; k < vertices; ++k) v[k] = std::min(v[k], start[k]);
    }
  }
  // Per (group, action, branch): into a product group, per axis and grid index the mass factor
  // m = (1 - p) f(0) + p f(1), the successor's cell and weight; into a singleton, the
  // likelihood per local state.
  std::vector<std::vector<std::vector<ProductBranch>>> table(num_groups);
  for (int gi = 0; gi < num_groups; ++gi) {
    const Group& g = sub.groups_[gi];
    if (g.size() != n) continue;
    table[gi].resize(g.actions.size());
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (const Branch& br : g.actions[k].branches) {
        ProductBranch pb;
        pb.next = br.next_group;
        pb.likelihood.assign(n, 0.0);
        for (const Entry& e : br.entries) pb.likelihood[e.from] += e.p;
        pb.product = sub.groups_[br.next_group].size() == n;
        if (pb.product) {
          for (const Entry& e : br.entries) {
            if (e.from != e.to) return false;
          }
          const std::vector<double>& l = pb.likelihood;
          for (double x : l) pb.scale += x;
          if (pb.scale <= 0) continue;
          pb.axes.resize(dims);
          for (int d = 0; d < dims; ++d) {
            double f1 = 0;
            for (int y = 0; y < n; ++y) f1 += ((y >> d) & 1) ? l[y] : 0;
            f1 /= pb.scale;
            ProductAxis& ax = pb.axes[d];
            ax.f1 = f1;
            ax.mass.resize(side);
            ax.weight.resize(side);
            ax.cell.assign(side, 0);
            for (int j = 0; j < side; ++j) {
              const double q1 = prob[j] * f1, q0 = (1 - prob[j]) * (1 - f1);
              ax.mass[j] = q0 + q1;
              if (q0 + q1 > 0) axis.Locate(q0, q1, &ax.cell[j], &ax.weight[j]);
            }
          }
        }
        table[gi][k].push_back(std::move(pb));
      }
    }
  }
  const double tolerance = sub.grid_tolerance_ * sub.scale_;  // 1e-8: a few 1e-4 for +-300
  if (sub.options_.tensor_grid_backups) {
    TensorSweeps(sub, *grid, table, tolerance, deadline);
    return true;
  }
  double w[kMaxGridDims];
  for (int sweep = 0; sweep < 100000 && !sub.Late(deadline); ++sweep) {
    double change = 0;
    for (int gi = 0; gi < num_groups; ++gi) {
      const Group& g = sub.groups_[gi];
      if (g.size() != n) continue;
      auto& v = grid->values[gi];
      for (int k = 0; k < vertices; ++k) {
        vertex_belief(k, b.data(), jv);
        double best = -std::numeric_limits<double>::infinity();
        for (std::size_t a = 0; a < g.actions.size(); ++a) {
          double value = Dot(g.actions[a].reward.data(), b.data(), n);
          for (const ProductBranch& pb : table[gi][a]) {
            const auto& nv = grid->values[pb.next];
            if (!pb.product) {
              value += sub.gamma_ * Dot(pb.likelihood.data(), b.data(), n) * nv[0];
              continue;
            }
            double mass = pb.scale;
            int base = 0;
            for (int d = 0; d < dims; ++d) {
              const ProductAxis& ax = pb.axes[d];
              mass *= ax.mass[jv[d]];
              base += ax.cell[jv[d]] * grid->stride[d];
              w[d] = ax.weight[jv[d]];
            }
            if (mass <= 0) continue;
            value += sub.gamma_ * mass * grid->Interpolate(nv.data() + base, w);
          }
          best = std::max(best, value);
        }
        if (best < v[k]) {
          change = std::max(change, v[k] - best);
          v[k] = best;
        }
      }
    }
    if (change < tolerance) break;
  }
  return true;
}

// Per product group: the best constant action (all branches into singletons: reports) per
// vertex, and per other action its constant part and tensor terms; then block Gauss-Seidel
// over the groups (last first: On-RAL's x4 .. x0, against the order of the steps), each
// group's vertices at once from the values before its update, every value the min of itself
// and its backup (valid as in SolveGrid()).
void Solver::TensorSweeps(const Solver& sub, ProductGrid& grid,
                          const std::vector<std::vector<std::vector<ProductBranch>>>& table, double tolerance,
                          Clock::time_point deadline) {
  const int dims = grid.dims, side = grid.side, n = 1 << dims;
  const int vertices = grid.stride[dims - 1] * side;
  const int num_groups = static_cast<int>(sub.groups_.size());
  const std::vector<double>& prob = grid.axis.probability;
  std::vector<std::vector<double>> constant_best(num_groups);
  std::vector<std::vector<SeparableAction>> actions(num_groups);
  std::vector<double> scratch0, scratch1;
  for (int gi = 0; gi < num_groups; ++gi) {
    const Group& g = sub.groups_[gi];
    if (g.size() != n) continue;
    constant_best[gi].assign(vertices, -std::numeric_limits<double>::infinity());
    for (std::size_t a = 0; a < g.actions.size(); ++a) {
      std::vector<const ProductBranch*> singles;
      std::vector<std::vector<const ProductBranch*>> into(num_groups);
      SeparableAction sa;
      for (const ProductBranch& pb : table[gi][a]) {
        if (!pb.product) {
          singles.push_back(&pb);
          continue;
        }
        bool stays = true;
        for (const ProductAxis& ax : pb.axes) stays = stays && std::abs(ax.f1 - 0.5) <= 1e-12;
        if (stays) {
          sa.stays.emplace_back(pb.next, pb.scale / n);
        } else {
          into[pb.next].push_back(&pb);
        }
      }
      const bool constant_action = sa.stays.empty() &&
          std::all_of(into.begin(), into.end(), [](const auto& v) { return v.empty(); });
      std::vector<double> c = g.actions[a].reward;  // reward and branches into singletons: linear in b
      for (const ProductBranch* pb : singles) {
        for (int y = 0; y < n; ++y) c[y] += sub.gamma_ * pb->likelihood[y] * grid.values[pb->next][0];
      }
      if (constant_action) {
        MultilinearOnGrid(c, prob, dims, &scratch0, &scratch1);
        for (int v = 0; v < vertices; ++v) constant_best[gi][v] = std::max(constant_best[gi][v], scratch0[v]);
        continue;
      }
      sa.c = std::move(c);
      for (const auto& branches : into) {
        if (!branches.empty()) AddTensorTerms(branches, dims, side, &sa.terms);
      }
      actions[gi].push_back(std::move(sa));
    }
  }
  std::vector<double> best(vertices), value(vertices), buffer0(vertices), buffer1(vertices), constant;
  for (int sweep = 0; sweep < 100000 && !sub.Late(deadline); ++sweep) {
    double change = 0;
    for (int gi = num_groups - 1; gi >= 0; --gi) {
      if (constant_best[gi].empty()) continue;
      best = constant_best[gi];
      for (const SeparableAction& sa : actions[gi]) {
        // value = constant + gamma (sum of the terms + sum of the stays); the usual one term
        // and at most one stay in a single pass with the max.
        MultilinearOnGrid(sa.c, prob, dims, &constant, &scratch1);
        const double* partial = constant.data();
        bool done = false;
        for (const TensorTerm& term : sa.terms) {
          const double* in = grid.values[term.next].data();
          double* out = buffer0.data();
          for (int d = 0; d < dims; ++d) {
            ApplyAlongAxis(term.axes[d], side, grid.stride[d], vertices, in, out);
            in = out;
            out = out == buffer0.data() ? buffer1.data() : buffer0.data();
          }
          const double gamma = sub.gamma_;
          if (&term == &sa.terms.back() && sa.stays.size() <= 1) {
            if (sa.stays.empty()) {
              for (int v = 0; v < vertices; ++v) best[v] = std::max(best[v], partial[v] + gamma * in[v]);
            } else {
              const double* nv = grid.values[sa.stays[0].first].data();
              const double f = sa.stays[0].second;
              for (int v = 0; v < vertices; ++v) best[v] = std::max(best[v], partial[v] + gamma * (in[v] + f * nv[v]));
            }
            done = true;
            break;
          }
          for (int v = 0; v < vertices; ++v) value[v] = partial[v] + gamma * in[v];
          partial = value.data();
        }
        if (done) continue;
        if (partial != value.data()) value.assign(partial, partial + vertices);
        for (const auto& [next, factor] : sa.stays) {
          const std::vector<double>& nv = grid.values[next];
          for (int v = 0; v < vertices; ++v) value[v] += sub.gamma_ * factor * nv[v];
        }
        for (int v = 0; v < vertices; ++v) best[v] = std::max(best[v], value[v]);
      }
      // current = min(current, best) and the largest decrease, without branches (four partial
      // maxima, so that it vectorises; a max is exact in any order).
      double* current = grid.values[gi].data();
      double largest[4] = {change, change, change, change};
      int v = 0;
      for (; v + 4 <= vertices; v += 4) {
        for (int w = 0; w < 4; ++w) {
          largest[w] = std::max(largest[w], current[v + w] - best[v + w]);
          current[v + w] = std::min(current[v + w], best[v + w]);
        }
      }
      for (; v < vertices; ++v) {
        largest[0] = std::max(largest[0], current[v] - best[v]);
        current[v] = std::min(current[v], best[v]);
      }
      change = std::max(std::max(largest[0], largest[1]), std::max(largest[2], largest[3]));
    }
    if (change < tolerance) break;
  }
}

// Value iteration on the grid from the chord of the fast informed bound's corners (valid: V
// is convex), Gauss-Seidel, each value the min of itself and its backup (so always valid),
// until the largest change is below 1e-9 of the value scale or the deadline.
void Solver::SolveGrid(Solver& sub, int points, Clock::time_point deadline, GridBound* grid) {
  grid->SetAxis(points, grid->range);
  grid->values.resize(sub.groups_.size());
  for (std::size_t gi = 0; gi < sub.groups_.size(); ++gi) {
    const Group& g = sub.groups_[gi];
    auto& v = grid->values[gi];
    if (g.size() == 1) {
      const std::vector<double>& corner = g.upper.corner();
      v = {corner[0]};
    } else {
      const std::vector<double>& corner = g.upper.corner();
      v.resize(points + 2);
      for (int j = 0; j < points + 2; ++j) {
        v[j] = (1 - grid->probability[j]) * corner[0] + grid->probability[j] * corner[1];
      }
    }
  }
  const double tolerance = 1e-9 * sub.scale_;
  for (int sweep = 0; sweep < 100000 && !sub.Late(deadline); ++sweep) {
    double change = 0;
    for (std::size_t gi = 0; gi < sub.groups_.size(); ++gi) {
      const Group& g = sub.groups_[gi];
      auto& v = grid->values[gi];
      for (std::size_t j = 0; j < v.size(); ++j) {
        const double b[2] = {g.size() == 1 ? 1.0 : 1 - grid->probability[j], grid->probability[j]};
        double best = -std::numeric_limits<double>::infinity();
        for (const GroupAction& ga : g.actions) {
          double value = ga.reward[0] * b[0] + (g.size() == 2 ? ga.reward[1] * b[1] : 0.0);
          for (const Branch& br : ga.branches) {
            double tau[2] = {0, 0};
            for (const Entry& e : br.entries) tau[e.to] += b[e.from] * e.p;
            value += sub.gamma_ * grid->Eval(br.next_group, tau[0], tau[1]);
          }
          best = std::max(best, value);
        }
        if (best < v[j]) {
          change = std::max(change, v[j] - best);
          v[j] = best;
        }
      }
    }
    if (change < tolerance) break;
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
      start_ + std::chrono::duration_cast<Clock::duration>(
                   std::chrono::duration<double>(options_.relaxation_seconds_fraction * options_.max_seconds));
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
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return states(a) > states(b); });
  }
  const auto large_deadline = std::max(
      relaxation_deadline,
      start_ + std::chrono::duration_cast<Clock::duration>(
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
          late.ok[j] = PrepareRelaxation(late.indices[j], 1, large_deadline, large_deadline, &late.prepared[j], false,
                                         nullptr, &stop);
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
