// The relaxations' grid bounds: their value iteration, tensor terms, interpolation.
#include "plan/solver/grid_bounds.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace onral::plan::solver_internal {

AxisOperator MakeAxisOperator(const std::vector<const ProductAxis*>& rep,
                              const std::vector<double>& sigma, int side) {
  AxisOperator op;
  op.width = 2 * static_cast<int>(rep.size());
  op.column.assign(static_cast<std::size_t>(side) * op.width, 0);
  op.value.assign(op.column.size(), 0.0);
  for (int j = 0; j < side; ++j) {
    for (std::size_t t = 0; t < rep.size(); ++t) {
      const ProductAxis& ax = *rep[t];
      const std::size_t at = static_cast<std::size_t>(j) * op.width + 2 * t;
      const double m = sigma[t] * ax.mass[j];
      op.column[at] = ax.cell[j];
      op.column[at + 1] = std::min(ax.cell[j] + 1, side - 1);
      op.value[at] = m * (1 - ax.weight[j]);
      op.value[at + 1] = m * ax.weight[j];
    }
  }
  return op;
}

void AddTensorTerms(const std::vector<const ProductBranch*>& branches, int dims, int side,
                    std::vector<TensorTerm>* terms) {
  constexpr double kSame = 1e-12;
  std::vector<std::vector<const ProductAxis*>> components(dims);
  std::vector<std::vector<int>> tuple(branches.size(), std::vector<int>(dims));
  long combinations = 1;
  for (int d = 0; d < dims; ++d) {
    for (std::size_t b = 0; b < branches.size(); ++b) {
      const ProductAxis& ax = branches[b]->axes[d];
      int t = 0;
      while (t < static_cast<int>(components[d].size()) &&
             std::abs(components[d][t]->f1 - ax.f1) > kSame)
        ++t;
      if (t == static_cast<int>(components[d].size())) components[d].push_back(&ax);
      tuple[b][d] = t;
    }
    combinations *= static_cast<long>(components[d].size());
  }
  bool cartesian = combinations == static_cast<long>(branches.size());
  if (cartesian) {
    std::vector<std::vector<int>> sorted = tuple;
    std::sort(sorted.begin(), sorted.end());
    cartesian = std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end();
  }
  std::vector<std::vector<double>> sigma(dims);
  if (cartesian) {
    // sigma from the branches that differ from branch 0 in one axis; then every scale checked.
    for (int d = 0; d < dims; ++d) {
      sigma[d].assign(components[d].size(), 1.0);
      for (std::size_t t = 0; t < components[d].size(); ++t) {
        std::vector<int> other = tuple[0];
        other[d] = static_cast<int>(t);
        const auto at = std::find(tuple.begin(), tuple.end(), other) - tuple.begin();
        sigma[d][t] = branches[at]->scale / branches[0]->scale;
      }
    }
    for (double& x : sigma[0]) x *= branches[0]->scale;
    for (std::size_t b = 0; b < branches.size() && cartesian; ++b) {
      double product = 1;
      for (int d = 0; d < dims; ++d) product *= sigma[d][tuple[b][d]];
      cartesian = std::abs(product - branches[b]->scale) <= 1e-9 * branches[b]->scale;
    }
  }
  if (cartesian) {
    TensorTerm term;
    term.next = branches[0]->next;
    for (int d = 0; d < dims; ++d)
      term.axes.push_back(MakeAxisOperator(components[d], sigma[d], side));
    terms->push_back(std::move(term));
    return;
  }
  for (const ProductBranch* b : branches) {
    TensorTerm term;
    term.next = b->next;
    for (int d = 0; d < dims; ++d) {
      term.axes.push_back(MakeAxisOperator({&b->axes[d]}, {d == 0 ? b->scale : 1.0}, side));
    }
    terms->push_back(std::move(term));
  }
}

std::vector<double> InterpolateOnGrid(const ProductGrid& coarse, int group,
                                      const std::vector<double>& prob) {
  const int side = static_cast<int>(prob.size()), from = coarse.side;
  std::vector<int> cell(side);
  std::vector<double> weight(side);
  for (int j = 0; j < side; ++j) coarse.axis.Locate(1 - prob[j], prob[j], &cell[j], &weight[j]);
  std::vector<double> current = coarse.values[group], next;
  int low = 1;
  for (int d = 0; d < coarse.dims; ++d) {
    const int high = static_cast<int>(current.size()) / (low * from);
    next.resize(static_cast<std::size_t>(low) * side * high);
    for (int h = 0; h < high; ++h) {
      for (int j = 0; j < side; ++j) {
        const double* left = current.data() + (static_cast<std::size_t>(h) * from + cell[j]) * low;
        const double* right = left + (cell[j] + 1 < from ? low : 0);
        double* out = next.data() + (static_cast<std::size_t>(h) * side + j) * low;
        for (int l = 0; l < low; ++l) out[l] = (1 - weight[j]) * left[l] + weight[j] * right[l];
      }
    }
    current.swap(next);
    low *= side;
  }
  return current;
}

namespace {

using BranchTable =
    std::vector<std::vector<std::vector<ProductBranch>>>;  // [group][action][branch]

// Per (group, action, branch) of the product groups: into a product group, per axis and grid
// index the mass factor m = (1 - p) f(0) + p f(1), the successor's cell and weight; into a
// singleton, the likelihood per local state. False where a branch into a product group moves
// the local state (no grid then).
bool TabulateBranches(const GridModel& model, int dims, const GridBound& axis, BranchTable* out) {
  const int num_groups = static_cast<int>(model.groups.size()), n = 1 << dims,
            side = axis.points + 2;
  const std::vector<double>& prob = axis.probability;
  BranchTable& table = *out;
  table.assign(num_groups, {});
  for (int gi = 0; gi < num_groups; ++gi) {
    const Group& g = model.groups[gi];
    if (g.size() != n) continue;
    table[gi].resize(g.actions.size());
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (const Branch& br : g.actions[k].branches) {
        ProductBranch pb;
        pb.next = br.next_group;
        pb.likelihood.assign(n, 0.0);
        for (const Entry& e : br.entries) pb.likelihood[e.from] += e.p;
        pb.product = model.groups[br.next_group].size() == n;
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
  return true;
}

// SolveProductGrid()'s sweeps vertex by vertex (Gauss-Seidel): each vertex's backup
// interpolates its successors on the grid.
void VertexSweeps(const GridModel& model, ProductGrid& grid, const BranchTable& table,
                  double tolerance, Clock::time_point deadline) {
  const int dims = grid.dims, side = grid.side, n = 1 << dims;
  const int num_groups = static_cast<int>(model.groups.size());
  const int vertices = grid.stride[dims - 1] * side;
  const std::vector<double>& prob = grid.axis.probability;
  // Vertex v: index j_d = (v / stride_d) % side per axis; its product belief.
  auto vertex_belief = [&](int v, double* b, int* j) {
    for (int d = 0; d < dims; ++d) j[d] = (v / grid.stride[d]) % side;
    for (int y = 0; y < n; ++y) {
      double x = 1;
      for (int d = 0; d < dims; ++d) x *= ((y >> d) & 1) ? prob[j[d]] : 1 - prob[j[d]];
      b[y] = x;
    }
  };
  std::vector<double> b(n);
  int jv[kMaxGridDims];
  double w[kMaxGridDims];
  for (int sweep = 0; sweep < 100000 && !model.late(deadline); ++sweep) {
    double change = 0;
    for (int gi = 0; gi < num_groups; ++gi) {
      const Group& g = model.groups[gi];
      if (g.size() != n) continue;
      auto& v = grid.values[gi];
      for (int k = 0; k < vertices; ++k) {
        vertex_belief(k, b.data(), jv);
        double best = -std::numeric_limits<double>::infinity();
        for (std::size_t a = 0; a < g.actions.size(); ++a) {
          double value = Dot(g.actions[a].reward.data(), b.data(), n);
          for (const ProductBranch& pb : table[gi][a]) {
            const auto& nv = grid.values[pb.next];
            if (!pb.product) {
              value += model.gamma * Dot(pb.likelihood.data(), b.data(), n) * nv[0];
              continue;
            }
            double mass = pb.scale;
            int base = 0;
            for (int d = 0; d < dims; ++d) {
              const ProductAxis& ax = pb.axes[d];
              mass *= ax.mass[jv[d]];
              base += ax.cell[jv[d]] * grid.stride[d];
              w[d] = ax.weight[jv[d]];
            }
            if (mass <= 0) continue;
            value += model.gamma * mass * grid.Interpolate(nv.data() + base, w);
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
}

// Per product group: the best constant action's values at the vertices (its branches all into
// singletons: On-RAL's reports), and the other actions as separable ones (their constant part
// and tensor terms).
void SeparateActions(const GridModel& model, const ProductGrid& grid, const BranchTable& table,
                     std::vector<std::vector<double>>* best_constant,
                     std::vector<std::vector<SeparableAction>>* separable) {
  const int dims = grid.dims, side = grid.side, n = 1 << dims;
  const int vertices = grid.stride[dims - 1] * side;
  const int num_groups = static_cast<int>(model.groups.size());
  const std::vector<double>& prob = grid.axis.probability;
  std::vector<std::vector<double>>& constant_best = *best_constant;
  std::vector<std::vector<SeparableAction>>& actions = *separable;
  constant_best.assign(num_groups, {});
  actions.assign(num_groups, {});
  std::vector<double> scratch0, scratch1;
  for (int gi = 0; gi < num_groups; ++gi) {
    const Group& g = model.groups[gi];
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
      const bool constant_action =
          sa.stays.empty() &&
          std::all_of(into.begin(), into.end(), [](const auto& v) { return v.empty(); });
      std::vector<double> c =
          g.actions[a].reward;  // reward and branches into singletons: linear in b
      for (const ProductBranch* pb : singles) {
        for (int y = 0; y < n; ++y)
          c[y] += model.gamma * pb->likelihood[y] * grid.values[pb->next][0];
      }
      if (constant_action) {
        MultilinearOnGrid(c, prob, dims, &scratch0, &scratch1);
        for (int v = 0; v < vertices; ++v)
          constant_best[gi][v] = std::max(constant_best[gi][v], scratch0[v]);
        continue;
      }
      sa.c = std::move(c);
      for (const auto& branches : into) {
        if (!branches.empty()) AddTensorTerms(branches, dims, side, &sa.terms);
      }
      actions[gi].push_back(std::move(sa));
    }
  }
}

// SeparateActions(), then block Gauss-Seidel over the groups (last first: On-RAL's x4 .. x0,
// against the order of the steps), each group's vertices at once from the values before its
// update, every value the min of itself and its backup (valid as in SolveGrid()).
void TensorSweeps(const GridModel& model, ProductGrid& grid, const BranchTable& table,
                  double tolerance, Clock::time_point deadline) {
  const int dims = grid.dims, side = grid.side;
  const int vertices = grid.stride[dims - 1] * side;
  const int num_groups = static_cast<int>(model.groups.size());
  const std::vector<double>& prob = grid.axis.probability;
  std::vector<std::vector<double>> constant_best;
  std::vector<std::vector<SeparableAction>> actions;
  SeparateActions(model, grid, table, &constant_best, &actions);
  std::vector<double> scratch1;
  std::vector<double> best(vertices), value(vertices), buffer0(vertices), buffer1(vertices),
      constant;
  for (int sweep = 0; sweep < 100000 && !model.late(deadline); ++sweep) {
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
          const double gamma = model.gamma;
          if (&term == &sa.terms.back() && sa.stays.size() <= 1) {
            if (sa.stays.empty()) {
              for (int v = 0; v < vertices; ++v)
                best[v] = std::max(best[v], partial[v] + gamma * in[v]);
            } else {
              const double* nv = grid.values[sa.stays[0].first].data();
              const double f = sa.stays[0].second;
              for (int v = 0; v < vertices; ++v)
                best[v] = std::max(best[v], partial[v] + gamma * (in[v] + f * nv[v]));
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
          for (int v = 0; v < vertices; ++v) value[v] += model.gamma * factor * nv[v];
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

}  // namespace

// The product grid by value iteration, as SolveGrid(): from the chord of the fast informed
// bound's corners (valid: V is convex), each value the min of itself and its backup; vertex
// by vertex (Gauss-Seidel) or, with tensor_grid_backups, all vertices of a group at once
// (TensorSweeps()). Every vertex is a product belief and every branch into a product group
// multiplies it by a rank-one likelihood c prod_d f_d(y_d) (DetectFactored() checked it), so
// a vertex's successor is the product of per-axis updates: tabulated once per (branch, axis,
// grid index).
bool SolveProductGrid(const GridModel& model, int dims, int points, double range,
                      Clock::time_point deadline, ProductGrid* grid) {
  const int num_groups = static_cast<int>(model.groups.size()), n = 1 << dims;
  for (int gi = 0; gi < num_groups; ++gi) {
    const int size = model.groups[gi].size();
    if (size != 1 &&
        !(size == n && !model.factored_dims.empty() && model.factored_dims[gi] == dims))
      return false;
  }
  // A grid half as fine first: its bound at the vertices starts this one near its values (fewer
  // sweeps than from the chord of the corners).
  // Out of time: the coarse grid as it is (valid), or none at all (false: not used).
  ProductGrid coarse;
  const bool have_coarse = model.tensor_backups && points >= 2 * kMinCoarseGridPoints &&
                           SolveProductGrid(model, dims, points / 2, range, deadline, &coarse);
  if (model.late(deadline)) {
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
  std::vector<double> scratch;
  grid->values.assign(num_groups, {});
  for (int gi = 0; gi < num_groups; ++gi) {
    const Group& g = model.groups[gi];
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
  BranchTable table;
  if (!TabulateBranches(model, dims, axis, &table)) return false;
  const double tolerance = model.tolerance * model.scale;
  if (model.tensor_backups) {
    TensorSweeps(model, *grid, table, tolerance, deadline);
    return true;
  }
  VertexSweeps(model, *grid, table, tolerance, deadline);
  return true;
}

// Value iteration on the grid from the chord of the fast informed bound's corners (valid: V
// is convex), Gauss-Seidel, each value the min of itself and its backup (so always valid),
// until the largest change is below 1e-9 of the value scale or the deadline.
void SolveGrid(const GridModel& model, int points, Clock::time_point deadline, GridBound* grid) {
  grid->SetAxis(points, grid->range);
  grid->values.resize(model.groups.size());
  for (std::size_t gi = 0; gi < model.groups.size(); ++gi) {
    const Group& g = model.groups[gi];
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
  const double tolerance = 1e-9 * model.scale;
  for (int sweep = 0; sweep < 100000 && !model.late(deadline); ++sweep) {
    double change = 0;
    for (std::size_t gi = 0; gi < model.groups.size(); ++gi) {
      const Group& g = model.groups[gi];
      auto& v = grid->values[gi];
      for (std::size_t j = 0; j < v.size(); ++j) {
        const double b[2] = {g.size() == 1 ? 1.0 : 1 - grid->probability[j], grid->probability[j]};
        double best = -std::numeric_limits<double>::infinity();
        for (const GroupAction& ga : g.actions) {
          double value = ga.reward[0] * b[0] + (g.size() == 2 ? ga.reward[1] * b[1] : 0.0);
          for (const Branch& br : ga.branches) {
            double tau[2] = {0, 0};
            for (const Entry& e : br.entries) tau[e.to] += b[e.from] * e.p;
            value += model.gamma * grid->Eval(br.next_group, tau[0], tau[1]);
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

}  // namespace onral::plan::solver_internal
