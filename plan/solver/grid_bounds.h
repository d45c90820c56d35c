// The relaxations' grid upper bounds: 1-D grids (GridBound) and 2-D to 4-D tensor grids
// (ProductGrid), their value iteration, and the tables and tensor terms it backs up with.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>
#include <vector>

#include "plan/solver/group.h"
#include "plan/solver/kernels.h"

namespace onral::plan::solver_internal {

// A relaxation's 1-D upper bound: per relaxation group (1 or 2 states) the values on a grid of
// P(local state 1): 0, then `points` probabilities uniform in log-odds over [-range, range],
// then 1. Between grid points the chord: V is convex, so the chord of upper values is an
// upper bound (the sawtooth argument in 1-D).
struct GridBound {
  int points = 0;
  double range = 24, step = 0;
  std::vector<double> probability;          // points + 2
  std::vector<std::vector<double>> values;  // per relaxation group: 1 or points + 2 values
  // The grid: `n` probabilities uniform in log-odds over [-r, r], between 0 and 1.
  void SetAxis(int n, double r) {
    points = n;
    range = r;
    step = 2 * range / (points - 1);
    probability.assign(points + 2, 0.0);
    probability.back() = 1;
    for (int j = 1; j <= points; ++j) probability[j] = 1 / (1 + std::exp(range - (j - 1) * step));
  }
  // The grid cell [probability[j], probability[j + 1]] holding P(state 1) = q1 / (q0 + q1) and
  // the weight w of its right end (q0 + q1 > 0).
  void Locate(double q0, double q1, int* j, double* w) const {
    if (q1 <= 0) {
      *j = 0, *w = 0;
      return;
    }
    if (q0 <= 0) {
      *j = points, *w = 1;
      return;
    }
    Cell(std::log(q1 / q0), q1 / (q0 + q1), j, w);
  }
  // Locate() from p = P(state 1) and its log-odds lo = log(p / (1 - p)).
  void LocateOdds(double p, double lo, int* j, double* w) const {
    if (p <= 0) {
      *j = 0, *w = 0;
      return;
    }
    if (p >= 1) {
      *j = points, *w = 1;
      return;
    }
    Cell(lo, p, j, w);
  }
  // The cell of an interior p (log-odds lo).
  void Cell(double lo, double p, int* j, double* w) const {
    const double x = (lo + range) / step;
    *j = x < 0 ? 0 : x >= points - 1 ? points : 1 + static_cast<int>(x);
    *w = std::clamp((p - probability[*j]) / (probability[*j + 1] - probability[*j]), 0.0, 1.0);
  }
  // Upper bound at the (unnormalised) belief mass * (1 - p, p) over the group's local states,
  // lo the log-odds of p.
  double EvalOdds(int group, double mass, double p, double lo) const {
    return Chord(group, mass, [&](int* j, double* w) { LocateOdds(p, lo, j, w); });
  }
  // The same at the (unnormalised) belief (q0, q1).
  double Eval(int group, double q0, double q1) const {
    return Chord(group, q0 + q1, [&](int* j, double* w) { Locate(q0, q1, j, w); });
  }
  // mass times the chord of the group's values in the cell `locate` finds.
  template <typename LocateCell>
  double Chord(int group, double mass, LocateCell locate) const {
    const std::vector<double>& v = values[group];
    if (v.size() == 1) return mass * v[0];
    if (mass <= 0) return 0;
    int j;
    double w;
    locate(&j, &w);
    return mass * (v[j] + w * (v[j + 1] - v[j]));
  }
};

constexpr int kMinCoarseGridPoints =
    15;                          // SolveProductGrid() starts finer grids from a coarser one
constexpr int kMaxGridDims = 4;  // product grids of up to 4 bits (pairs, triples, quads)
// Under a time limit only, a grid is worth more soon than settled (the trials wait for it, or
// it is computed beside them and attached when done): it stops where no value fell by more
// than this times the value scale in a sweep instead of 1e-8 (docs/notes/solver.md has the
// measurements). Under an iteration limit the grids settle to 1e-8.
constexpr double kTimeLimitedGridTolerance = 1e-6;

// A relaxation's k-D upper bound (k = 2, 3 or 4 bits): per relaxation group of 2^k states (product
// beliefs over the bits of the local state) the values on the tensor grid of `axis`'s
// probabilities; between grid points the multilinear interpolation in the k marginals. That
// is an upper bound: a product belief inside a cell is the convex combination of the cell's
// 2^k vertex beliefs with the multilinear weights, and V is convex. Singletons: one value.
struct ProductGrid {
  GridBound axis;                           // probabilities and the cell lookup (its values unused)
  int dims = 0, side = 0;                   // side = axis.points + 2
  std::vector<int> stride;                  // side^d
  std::vector<std::vector<double>> values;  // per group: 1 or side^dims (bit 0 fastest)
  // Multilinear interpolation of v around base with per-axis weights w (dims <= 4). A corner's
  // weight is the product of its axes' factors in axis order, built up axis by axis (the same
  // products, shared between corners); the corners summed in order.
  double Interpolate(const double* v, const double* w) const {
    double weight[1 << kMaxGridDims] = {1};
    int offset[1 << kMaxGridDims] = {0};
    for (int d = 0, count = 1; d < dims; ++d, count *= 2) {
      for (int c = 0; c < count; ++c) {
        weight[count + c] = weight[c] * w[d];
        offset[count + c] = offset[c] + stride[d];
        weight[c] *= 1 - w[d];
      }
    }
    double total = 0;
    for (int corner = 0; corner < (1 << dims); ++corner)
      total += weight[corner] * v[offset[corner]];
    return total;
  }
  // Eval() at a belief of the given mass whose axis d has P(1) = p[d] (log-odds lo[d]).
  double EvalOdds(int group, double mass, const double* p, const double* lo) const {
    const std::vector<double>& v = values[group];
    if (v.size() == 1) return mass * v[0];
    if (mass <= 0) return 0;
    int base = 0;
    double w[kMaxGridDims];
    for (int d = 0; d < dims; ++d) {
      int j;
      axis.LocateOdds(p[d], lo[d], &j, &w[d]);
      base += j * stride[d];
    }
    return mass * Interpolate(v.data() + base, w);
  }
  double Eval(int group, const double* b) const {
    const std::vector<double>& v = values[group];
    if (v.size() == 1) return b[0] * v[0];
    const int n = 1 << dims;
    double mass = 0;
    for (int y = 0; y < n; ++y) mass += b[y];
    if (mass <= 0) return 0;
    int base = 0;
    double w[kMaxGridDims];
    for (int d = 0; d < dims; ++d) {
      double q1 = 0;  // the same sum as adding zeros for the other states
      for (int y = 0; y < n; ++y) {
        if ((y >> d) & 1) q1 += b[y];
      }
      int j;
      axis.Locate(mass - q1, q1, &j, &w[d]);
      base += j * stride[d];
    }
    return mass * Interpolate(v.data() + base, w);
  }
};

// A branch into a product group as SolveProductGrid() tabulates it: the likelihood is
// scale * prod_d f_d(y_d) with f_d normalised; per axis d and grid index j the mass factor
// m = (1 - p_j) f_d(0) + p_j f_d(1) and the successor's cell and weight. Into a singleton:
// the likelihood per local state.
struct ProductAxis {
  double f1 = 0.5;  // f_d(1)
  std::vector<double> mass, weight;
  std::vector<int> cell;
};
struct ProductBranch {
  int next = 0;
  bool product = false;
  double scale = 0;
  std::vector<ProductAxis> axes;
  std::vector<double> likelihood;
};

// A product grid's backup as tensor products. At vertex j (a product belief) a branch of
// likelihood scale * prod_d f_d(y_d) contributes scale * prod_d m_d(j_d) times the
// multilinear interpolation at the successor, whose per-axis cells and weights depend on j_d
// only: sum_c V[c] prod_d B_d[j_d][c_d], B_d[j][cell] = m_d(j) (1 - w), B_d[j][cell + 1] =
// m_d(j) w. Over all vertices that is (B_0 x ... x B_{k-1}) V: k passes along one axis each,
// 2 entries a row. When an action's branches into a group are all combinations of per-axis
// components (On-RAL: observation z = (z_1 .. z_k), likelihood prod_d Theta_d(y_d, z_d)), their
// sum is a single tensor product of A_d = sum_t sigma_dt B_dt: k passes with 2T entries a row
// (T = 2) for all 2^k observations together, instead of 2^k interpolations of 2^k corners at
// every vertex. (AxisOperator: kernels.h.)
struct TensorTerm {  // sum of branches into group `next`: (A_0 x ... x A_{k-1}) V_next
  int next = 0;
  std::vector<AxisOperator> axes;
};
struct SeparableAction {
  // Reward and branches into singletons, linear in the belief: per state y (the per-vertex
  // values, multilinear in the vertex's probabilities, are expanded at every sweep: about 2
  // operations a vertex, where storing them for every action cost more in page faults).
  std::vector<double> c;
  std::vector<TensorTerm> terms;
  std::vector<std::pair<int, double>> stays;  // (next, factor): the successor is the vertex itself
};

// One axis of a tensor term: the per-component matrices B_dt (component t = the branches'
// f_d(1), `rep` gives each component's tabulated axis) weighted by sigma_dt.
AxisOperator MakeAxisOperator(const std::vector<const ProductAxis*>& rep,
                              const std::vector<double>& sigma, int side);

// The branches of one action into one product group as tensor terms: one term for all when
// they are the combinations of per-axis components with scales prod_d sigma_d(t_d), else one
// term per branch (always possible: each likelihood is rank one).
void AddTensorTerms(const std::vector<const ProductBranch*>& branches, int dims, int side,
                    std::vector<TensorTerm>* terms);

// A product grid's bound in one group at the vertices of a finer tensor grid with the axis
// probabilities `prob`: the multilinear interpolation axis by axis, as ProductGrid::Eval().
std::vector<double> InterpolateOnGrid(const ProductGrid& coarse, int group,
                                      const std::vector<double>& prob);

// What the grids' value iteration reads of a relaxation's model: its groups (actions,
// branches, and the fast informed bound's corners to start from), which of them hold product
// beliefs, and when to stop.
struct GridModel {
  const std::vector<Group>& groups;
  const std::vector<int>& factored_dims;
  double gamma = 0, scale = 1;
  bool tensor_backups = true;  // SolverOptions::tuning.tensor_grid_backups
  double tolerance = 1e-8;     // product grids settle where no value fell by more (times scale)
  std::function<bool(Clock::time_point)> late;  // past the deadline or told to stop
};

// A 1-D grid of `points` (per group of 1 or 2 states) by value iteration from the chord of the
// corners, Gauss-Seidel, until the largest change is below 1e-9 of the scale or the deadline;
// every iterate is an upper bound.
void SolveGrid(const GridModel& model, int points, Clock::time_point deadline, GridBound* grid);

// A product grid over `dims` bits, `points` per axis over [-range, range] in log-odds. False
// when a group is neither a product group over `dims` bits nor a singleton, or no grid fits
// the deadline.
bool SolveProductGrid(const GridModel& model, int dims, int points, double range,
                      Clock::time_point deadline, ProductGrid* grid);

}  // namespace onral::plan::solver_internal
