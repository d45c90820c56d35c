#include "plan/solver.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <thread>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/check.h"
#include "common/parallel.h"

namespace onral::plan {
namespace {

using Clock = std::chrono::steady_clock;

struct Entry {
  int from, to;  // local indices in the group and in the next group
  double p;      // T(s, a, s') O(z | a, s')
};
struct Branch {
  int observation = 0;
  int next_group = 0;
  bool keeps_belief = false;  // leads back to the same belief (a failed action observing none)
  std::vector<Entry> entries;
};
struct GroupAction {
  int action = 0;
  std::vector<double> reward;
  std::vector<Branch> branches;
};
struct UpperPoint {
  std::vector<double> belief;
  double delta = 0;  // v - belief . corner (< 0)
  mutable int uses = 1;  // times it gave the bound since the last prune
};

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

constexpr int kMinCoarseGridPoints = 15;  // SolveProductGrid() starts finer grids from a coarser one
constexpr int kMaxGridDims = 4;           // product grids of up to 4 bits (pairs, triples, quads)
// Under a time limit only, a grid is worth more soon than settled (the trials wait for it, or
// it is computed beside them and attached when done): it stops where no value fell by more
// than this times the value scale in a sweep (about 0.03 for +-300) instead of 1e-8. The
// bench's N=4 model (60 s cap) to a gap of 1e-2: 10.79 -> 9.13 s with the 4-D grid beside the
// trials at 1e-6 (medians of 4), then 8.15 -> 6.80 s with the others at 1e-6 too (medians of
// 6, alternating); the gap after 60 s the same (6.19e-3 against 6.22e-3 with the 4-D grid at
// 1e-8). Under an iteration limit the grids settle to 1e-8 as before.
constexpr double kTimeLimitedGridTolerance = 1e-6;

// Where a product group's belief meets relaxation `relaxation`: its local bit `bit` is the
// relaxation's state, local0/local1 (bit 0/1) in relaxation group `group`.
struct DecompositionTerm {
  int relaxation = 0, bit = 0, group = 0, local0 = 0, local1 = 1;
};

// A relaxation's k-D upper bound (k = 2, 3 or 4 bits): per relaxation group of 2^k states (product
// beliefs over the bits of the local state) the values on the tensor grid of `axis`'s
// probabilities; between grid points the multilinear interpolation in the k marginals. That
// is an upper bound: a product belief inside a cell is the convex combination of the cell's
// 2^k vertex beliefs with the multilinear weights, and V is convex. Singletons: one value.
struct ProductGrid {
  GridBound axis;  // probabilities and the cell lookup (its values unused)
  int dims = 0, side = 0;  // side = axis.points + 2
  std::vector<int> stride;  // side^d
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
    for (int corner = 0; corner < (1 << dims); ++corner) total += weight[corner] * v[offset[corner]];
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
// every vertex.
struct AxisOperator {
  int width = 0;  // entries per row
  std::vector<int> column;
  std::vector<double> value;
};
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

// Where a product group's belief meets a relaxation over several bits: its local state y maps
// to local[y] in the relaxation's group `group` (the projection of a product belief).
struct SubsetTerm {
  int relaxation = 0, group = 0, size = 0;  // size: states of that group
  std::vector<int> local;
  // Where the relaxation's axis d is bit axis_bit[d] of y (complemented where axis_flip[d]),
  // for every y (On-RAL: always), the grid reads the group's marginals instead of the
  // projection: the same quantities, the log-odds of each bit taken once per Upper().
  bool by_bits = false;
  std::vector<int> axis_bit;
  std::vector<char> axis_flip;
};

// Sets term->by_bits, axis_bit and axis_flip from term->local (`dims` bits of y).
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

// One group of states that the observations reveal: beliefs live on its states only.
struct Group {
  std::vector<int> states;
  std::vector<GroupAction> actions;
  // Lower bound: alpha vectors, n values each, stored contiguously.
  std::vector<double> alpha;
  std::vector<int> alpha_action;
  mutable std::vector<int> alpha_uses;  // times chosen as the best vector since the last prune
  std::vector<long> alpha_serial;       // increasing: the order vectors were added (the scan cache)
  std::vector<double> alpha_sum, alpha_max;  // each vector's entries summed in order, and its largest
  long next_serial = 0;
  int alpha_after_prune = 0;
  // Upper bound: corner values and sawtooth points.
  std::vector<double> corner;
  std::vector<UpperPoint> points;
  // Factored groups: the points' deltas (column 0) and per bit i 1 / c_i and 1 / (1 - c_i) of
  // their marginals c (columns 1 + 2i, 2 + 2i), in the order of `points`: the sawtooth's scan
  // takes four points at a time.
  std::vector<std::vector<double>> point_columns;
  int points_after_prune = 0;
  // Factored groups (states {0,1}^N, beliefs always products): the sawtooth works on the
  // per-bit marginals.
  bool factored = false;
  std::vector<double> marginals;  // scratch
  // Product groups bounded by relaxations too: Upper = min(sawtooth, min over terms of U_i).
  std::vector<DecompositionTerm> decomposition;
  std::vector<SubsetTerm> subsets;  // relaxations over 2 or 3 bits (product grids)
  int size() const { return static_cast<int>(states.size()); }
  int num_alpha() const { return static_cast<int>(alpha_action.size()); }
  const double* vec(int k) const { return alpha.data() + static_cast<std::size_t>(k) * size(); }
};

// Keeps the vectors k of g for which keep(k) holds (keep may still change g.alpha_uses[k]),
// in their order: the scan cache relies on the order of the serials.
template <typename Keep>
void KeepVectors(Group& g, Keep keep) {
  const int n = g.size();
  int kept = 0;
  for (int k = 0; k < g.num_alpha(); ++k) {
    if (!keep(k)) continue;
    if (kept != k) {
      std::copy(g.vec(k), g.vec(k) + n, g.alpha.begin() + static_cast<std::ptrdiff_t>(kept) * n);
      g.alpha_action[kept] = g.alpha_action[k];
      g.alpha_uses[kept] = g.alpha_uses[k];
      g.alpha_serial[kept] = g.alpha_serial[k];
      g.alpha_sum[kept] = g.alpha_sum[k];
      g.alpha_max[kept] = g.alpha_max[k];
    }
    ++kept;
  }
  g.alpha.resize(static_cast<std::size_t>(kept) * n);
  g.alpha_action.resize(kept);
  g.alpha_uses.resize(kept);
  g.alpha_serial.resize(kept);
  g.alpha_sum.resize(kept);
  g.alpha_max.resize(kept);
}

// v[0] + ... + v[n-1] left to right, and the largest entry. Rounding is monotone, so where
// v >= w entry by entry both are at least w's: AddAlpha()'s test reads them first.
double SumInOrder(const double* v, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += v[i];
  return s;
}
double Largest(const double* v, int n) { return *std::max_element(v, v + n); }

// The product belief over the 2^dims local states of per-bit probabilities p (bit i of y set:
// p[i], else 1 - p[i]), each entry's factors multiplied in the order of the bits.
void ProductBelief(const double* p, int dims, double* b) {
  b[0] = 1;
  for (int i = 0, count = 1; i < dims; ++i, count *= 2) {
    for (int y = 0; y < count; ++y) {
      b[count + y] = b[y] * p[i];
      b[y] *= 1 - p[i];
    }
  }
}

// Appends vector v (g.size() values) with the next serial.
void AppendVector(Group& g, const double* v, int action, int uses) {
  g.alpha.insert(g.alpha.end(), v, v + g.size());
  g.alpha_action.push_back(action);
  g.alpha_uses.push_back(uses);
  g.alpha_serial.push_back(g.next_serial++);
  g.alpha_sum.push_back(SumInOrder(v, g.size()));
  g.alpha_max.push_back(Largest(v, g.size()));
}

double Dot(const double* a, const double* b, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

// The best of m vectors (n values each, contiguous) at up to kB beliefs given as columns
// (t[i * kB + j]: belief j at state i): best[j], value[j] as a scan with Dot() would give, bit
// for bit (each sum a multiply then an add per state, in state order, from 0). Lanes are GCC /
// Clang vector extensions of kWidth doubles; on x86-64 with AVX2 (checked at run time) lanes of
// four, else of two (SSE2). AVX2 brings no fused multiply-add, so the bits are the same on
// every machine.
template <int kWidth>
struct LaneType;
template <>
struct LaneType<2> {
  typedef double type __attribute__((vector_size(16)));
};
template <>
struct LaneType<4> {
  typedef double type __attribute__((vector_size(32)));
};

template <int kB, int kWidth>
__attribute__((always_inline)) inline void ScanColumnsBody(const double* alpha, int m, int n, const double* t,
                                                           int count, int* best, double* value) {
  typedef typename LaneType<kWidth>::type Lanes;
  constexpr int kL = kB / kWidth;
  // The best so far per belief and its vector's index (as a double: exact), kept in lanes;
  // two vectors at a time, so that twice as many sums are under way (each still in state order).
  Lanes top[kL], index[kL];
  for (int l = 0; l < kL; ++l) {
    for (int w = 0; w < kWidth; ++w) {
      top[l][w] = -std::numeric_limits<double>::infinity();
      index[l][w] = 0;
    }
  }
  auto keep = [&](const Lanes* acc, int k) {
    Lanes at;
    for (int w = 0; w < kWidth; ++w) at[w] = k;
    for (int l = 0; l < kL; ++l) {
      const auto better = acc[l] > top[l];  // the first of equals stays, as in a scan in order
      top[l] = better ? acc[l] : top[l];
      index[l] = better ? at : index[l];
    }
  };
  // The sums of kV vectors from a at the kB beliefs, side by side.
  auto sums = [&](const double* a, auto vectors, Lanes (*acc)[kL]) {
    constexpr int kV = decltype(vectors)::value;
    for (int v = 0; v < kV; ++v) {
      for (int l = 0; l < kL; ++l) acc[v][l] = Lanes{};
    }
    for (int i = 0; i < n; ++i) {
      Lanes av[kV];
      for (int v = 0; v < kV; ++v) {
        for (int w = 0; w < kWidth; ++w) av[v][w] = a[static_cast<std::size_t>(v) * n + i];
      }
      const double* row = t + static_cast<std::size_t>(i) * kB;
      for (int l = 0; l < kL; ++l) {
        Lanes r;
        std::memcpy(&r, row + kWidth * l, sizeof r);
        for (int v = 0; v < kV; ++v) acc[v][l] += av[v] * r;
      }
    }
  };
  Lanes acc[2][kL];
  int k = 0;
  for (; k + 2 <= m; k += 2) {
    sums(alpha + static_cast<std::size_t>(k) * n, std::integral_constant<int, 2>{}, acc);
    keep(acc[0], k);
    keep(acc[1], k + 1);
  }
  if (k < m) {
    sums(alpha + static_cast<std::size_t>(k) * n, std::integral_constant<int, 1>{}, acc);
    keep(acc[0], k);
  }
  for (int j = 0; j < count; ++j) {
    value[j] = top[j / kWidth][j % kWidth];
    best[j] = static_cast<int>(index[j / kWidth][j % kWidth]);
  }
}

template <int kB>
void ScanColumnsSse2(const double* alpha, int m, int n, const double* t, int count, int* best, double* value) {
  ScanColumnsBody<kB, 2>(alpha, m, n, t, count, best, value);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
template <int kB>
__attribute__((target("avx2"))) void ScanColumnsAvx2(const double* alpha, int m, int n, const double* t, int count,
                                                     int* best, double* value) {
  ScanColumnsBody<kB, 4>(alpha, m, n, t, count, best, value);
}
bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}
#endif

template <int kB>
void ScanColumns(const double* alpha, int m, int n, const double* t, int count, int* best, double* value) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (kB >= 4 && HasAvx2()) {
    ScanColumnsAvx2<kB>(alpha, m, n, t, count, best, value);
    return;
  }
#endif
  ScanColumnsSse2<kB>(alpha, m, n, t, count, best, value);
}

// dominated[k] = 1 where v >= w_k entry by entry, for the m vectors w_k (n values each,
// contiguous; sums[k] and largest[k] theirs, v_sum and v_largest v's); returns how many. A
// vector whose sum or largest entry is above v's is not (89% of them at N=4); the others are
// compared without branches, kWidth entries at a time: a test that stops at the first entry
// where w_k > v mispredicts where it stops. Comparisons are exact: the same on every machine.
template <int kWidth>
__attribute__((always_inline)) inline int DominatedBody(const double* v, double v_sum, double v_largest,
                                                        const double* alpha, const double* sums,
                                                        const double* largest, int m, int n, char* dominated) {
  typedef typename LaneType<kWidth>::type Lanes;
  const int whole = n / kWidth * kWidth;
  int count = 0;
  for (int k = 0; k < m; ++k) dominated[k] = (sums[k] <= v_sum) & (largest[k] <= v_largest);
  for (int k = 0; k < m; ++k) {
    if (!dominated[k]) continue;
    const double* w = alpha + static_cast<std::size_t>(k) * n;
    Lanes a, b;
    decltype(a >= b) above{};  // lanes where v >= w fails
    for (int i = 0; i < whole; i += kWidth) {
      std::memcpy(&a, v + i, sizeof a);
      std::memcpy(&b, w + i, sizeof b);
      above |= ~(a >= b);
    }
    bool all = true;
    for (int l = 0; l < kWidth; ++l) all &= above[l] == 0;
    for (int i = whole; i < n; ++i) all &= v[i] >= w[i];
    dominated[k] = all;
    count += all;
  }
  return count;
}

int DominatedSse2(const double* v, double v_sum, double v_largest, const double* alpha, const double* sums,
                  const double* largest, int m, int n, char* dominated) {
  return DominatedBody<2>(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx2"))) int DominatedAvx2(const double* v, double v_sum, double v_largest,
                                                  const double* alpha, const double* sums, const double* largest,
                                                  int m, int n, char* dominated) {
  return DominatedBody<4>(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
}
#endif

int Dominated(const double* v, double v_sum, double v_largest, const double* alpha, const double* sums,
              const double* largest, int m, int n, char* dominated) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (HasAvx2()) return DominatedAvx2(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
#endif
  return DominatedSse2(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
}

// The factored sawtooth over points in columns (column 0: delta < 0, increasing; column
// 1 + 2i / 2 + 2i: 1 / c_i and 1 / (1 - c_i) of each point's marginals c), at marginals p and
// mass: min(start, min over points of phi * delta), phi = mass * prod_i min(p_i / c_i,
// (1 - p_i) / (1 - c_i)); *best_point the point that gave it (else unchanged). The scan stops
// at the first point with mass * delta >= best. kWidth points at a time, each product in the
// order of i; a point is taken where every partial product times delta is below the best so
// far, in point order: the choice (and the bits) of a scan that stops a point's product as
// soon as it cannot win, one point at a time.
template <int kWidth>
__attribute__((always_inline)) inline double SawtoothBody(const std::vector<std::vector<double>>& columns, int dims,
                                                           std::size_t count, const double* p, double mass,
                                                           double start, std::size_t* best_point) {
  typedef typename LaneType<kWidth>::type Lanes;
  const double* delta = columns[0].data();
  double best = start;
  for (std::size_t k = 0; k < count; k += kWidth) {
    const std::size_t take = std::min<std::size_t>(kWidth, count - k);
    if (take < kWidth) {  // the last points, one at a time
      for (std::size_t j = k; j < count; ++j) {
        if (mass * delta[j] >= best) return best;
        double f = mass, top = mass * delta[j];
        for (int i = 0; i < dims; ++i) {
          f *= std::min(p[i] * columns[1 + 2 * i][j], (1 - p[i]) * columns[2 + 2 * i][j]);
          top = std::max(top, f * delta[j]);
        }
        if (top < best) {
          best = f * delta[j];
          *best_point = j;
        }
      }
      return best;
    }
    Lanes d, a, b;
    std::memcpy(&d, delta + k, sizeof d);
    Lanes phi = Lanes{} + mass, value;
    Lanes worst = phi * d;
    for (int i = 0; i < dims; ++i) {
      std::memcpy(&a, columns[1 + 2 * i].data() + k, sizeof a);
      std::memcpy(&b, columns[2 + 2 * i].data() + k, sizeof b);
      const Lanes pa = p[i] * a, pb = (1 - p[i]) * b;
      phi *= pb < pa ? pb : pa;  // std::min(pa, pb)
      value = phi * d;
      worst = worst > value ? worst : value;
    }
    value = phi * d;
    for (int l = 0; l < kWidth; ++l) {
      if (mass * delta[k + l] >= best) return best;
      if (worst[l] < best) {
        best = value[l];
        *best_point = k + l;
      }
    }
  }
  return best;
}

double SawtoothSse2(const std::vector<std::vector<double>>& columns, int dims, std::size_t count, const double* p,
                    double mass, double start, std::size_t* best_point) {
  return SawtoothBody<2>(columns, dims, count, p, mass, start, best_point);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx2"))) double SawtoothAvx2(const std::vector<std::vector<double>>& columns, int dims,
                                                    std::size_t count, const double* p, double mass, double start,
                                                    std::size_t* best_point) {
  return SawtoothBody<4>(columns, dims, count, p, mass, start, best_point);
}
#endif

double SawtoothColumns(const std::vector<std::vector<double>>& columns, int dims, std::size_t count, const double* p,
                       double mass, double start, std::size_t* best_point) {
  if (count == 0) return start;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (HasAvx2()) return SawtoothAvx2(columns, dims, count, p, mass, start, best_point);
#endif
  return SawtoothSse2(columns, dims, count, p, mass, start, best_point);
}

// One axis of a tensor term: the per-component matrices B_dt (component t = the branches'
// f_d(1), `rep` gives each component's tabulated axis) weighted by sigma_dt.
AxisOperator MakeAxisOperator(const std::vector<const ProductAxis*>& rep, const std::vector<double>& sigma,
                              int side) {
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

// The branches of one action into one product group as tensor terms: one term for all when
// they are the combinations of per-axis components with scales prod_d sigma_d(t_d), else one
// term per branch (always possible: each likelihood is rank one).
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
      while (t < static_cast<int>(components[d].size()) && std::abs(components[d][t]->f1 - ax.f1) > kSame) ++t;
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
    for (int d = 0; d < dims; ++d) term.axes.push_back(MakeAxisOperator(components[d], sigma[d], side));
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

// out = A applied along axis d of in (side^dims values, axis d of stride `inner`).
// On x86-64 also compiled for AVX2 (lanes of four instead of two, chosen at run time; no
// fused multiply-add, so the same bits).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target_clones("avx2", "default")))
#endif
void ApplyAlongAxis(const AxisOperator& op, int side, int inner, int vertices, const double* in, double* out) {
  const int block = inner * side;
  for (int o = 0; o < vertices; o += block) {
    for (int j = 0; j < side; ++j) {
      const int* col = op.column.data() + static_cast<std::size_t>(j) * op.width;
      const double* val = op.value.data() + static_cast<std::size_t>(j) * op.width;
      double* dst = out + o + j * inner;
      if (inner == 1) {
        double sum = 0;
        if (op.width == 4) {  // the usual case, unrolled: the same sum in the same order
          sum += val[0] * in[o + col[0]];
          sum += val[1] * in[o + col[1]];
          sum += val[2] * in[o + col[2]];
          sum += val[3] * in[o + col[3]];
        } else {
          for (int e = 0; e < op.width; ++e) sum += val[e] * in[o + col[e]];
        }
        *dst = sum;
        continue;
      }
      if (op.width == 4) {  // the usual case (two observations per axis), in one pass
        const double a0 = val[0], a1 = val[1], a2 = val[2], a3 = val[3];
        const double* s0 = in + o + col[0] * inner;
        const double* s1 = in + o + col[1] * inner;
        const double* s2 = in + o + col[2] * inner;
        const double* s3 = in + o + col[3] * inner;
        for (int i = 0; i < inner; ++i) dst[i] = a0 * s0[i] + a1 * s1[i] + a2 * s2[i] + a3 * s3[i];
        continue;
      }
      std::fill(dst, dst + inner, 0.0);
      for (int e = 0; e < op.width; ++e) {
        const double a = val[e];
        const double* src = in + o + col[e] * inner;
        for (int i = 0; i < inner; ++i) dst[i] += a * src[i];
      }
    }
  }
}

// sum_y c[y] b_v(y) at every vertex v of a tensor grid (b_v the product belief of the grid
// probabilities `prob` along each axis; bit d of y is axis d, bit 0 fastest), axis by axis:
// (2, .., 2) -> (side, 2, .., 2) -> ... -> (side, .., side). Into *out, with *scratch (both
// reused: no allocation when large enough).
void MultilinearOnGrid(const std::vector<double>& c, const std::vector<double>& prob, int dims,
                       std::vector<double>* out, std::vector<double>* scratch) {
  const int side = static_cast<int>(prob.size());
  // The last pass writes *out: start in whichever buffer makes that so.
  std::vector<double>* current = dims % 2 == 0 ? out : scratch;
  std::vector<double>* next = dims % 2 == 0 ? scratch : out;
  current->assign(c.begin(), c.end());
  int low = 1;  // product of the expanded axes' sizes
  for (int d = 0; d < dims; ++d) {
    const int high = static_cast<int>(current->size()) / (low * 2);
    next->resize(static_cast<std::size_t>(low) * side * high);
    for (int h = 0; h < high; ++h) {
      const double* zero = current->data() + static_cast<std::size_t>(h) * 2 * low;
      const double* one = zero + low;
      for (int j = 0; j < side; ++j) {
        double* to = next->data() + (static_cast<std::size_t>(h) * side + j) * low;
        for (int l = 0; l < low; ++l) to[l] = (1 - prob[j]) * zero[l] + prob[j] * one[l];
      }
    }
    std::swap(current, next);
    low *= side;
  }
}

// A product grid's bound in one group at the vertices of a finer tensor grid with the axis
// probabilities `prob`: the multilinear interpolation axis by axis, as ProductGrid::Eval().
std::vector<double> InterpolateOnGrid(const ProductGrid& coarse, int group, const std::vector<double>& prob) {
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

int FindRoot(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

class Solver {
 public:
  Solver(const Pomdp& pomdp, const SolverOptions& options) : pomdp_(pomdp), options_(options) {
    gamma_ = pomdp.discount();
    BuildGroups();
    BuildBranches();
    DetectFactored();
  }

  SolverResult Run(const SolverCallback& callback);

 private:
  void BuildGroups();
  void BuildBranches();
  void DetectFactored();
  bool GroupLegal(int s, int a) const { return group_legal_[group_of_[s]][a] != 0; }
  std::vector<char> AbsorbingStates() const;
  void InitLower();
  void InitUpper();
  // What a relaxation adds to the product groups (AttachRelaxation()).
  struct RelaxationTerms {
    bool single = false;
    std::vector<char> has_term;
    std::vector<DecompositionTerm> terms;
    std::vector<SubsetTerm> subset_terms;
  };
  // Checks relaxation `index` against the model and computes its grid bound within its share
  // of the time to `deadline`: 1 / `remaining`, the relaxations still to prepare per thread,
  // this one included (the model's own grid or one of 4 bits: all of the time to
  // `large_deadline`); false when a check fails. Reads the model and writes only the
  // relaxation's own grid, so relaxations can be prepared on several threads. With `defer`,
  // those large grids are not computed: *deferred is set and false returned. The grids'
  // sweeps stop early where `cancel` is set.
  bool PrepareRelaxation(int index, int remaining, Clock::time_point deadline, Clock::time_point large_deadline,
                         RelaxationTerms* out, bool defer = false, bool* deferred = nullptr,
                         const std::atomic<bool>* cancel = nullptr);
  void AttachRelaxation(RelaxationTerms& prepared);
  static void SolveGrid(Solver& sub, int points, Clock::time_point deadline, GridBound* grid);
  // Both need sub.InitUpper() first. SolveProductGrid(): false when a group of `sub` is
  // neither a product group over `dims` bits nor a singleton, or no grid fits the deadline.
  static bool SolveProductGrid(Solver& sub, int dims, int points, double range, Clock::time_point deadline,
                               ProductGrid* grid);
  // SolveProductGrid()'s value iteration with tensor-product backups (TensorTerm).
  static void TensorSweeps(const Solver& sub, ProductGrid& grid,
                           const std::vector<std::vector<std::vector<ProductBranch>>>& table, double tolerance,
                           Clock::time_point deadline);

  // The best vector at b (the first of equals) and its value; touches nothing, so threads can
  // share it. Four vectors at a time, each sum over the states in order (the bits of Dot()):
  // four independent sums instead of one chain of additions.
  double BestVector(const Group& g, const double* b, int* best) const { return BestVectorFrom(g, b, 0, best); }
  // BestVector() among the vectors from index `first` on (-infinity when there are none).
  double BestVectorFrom(const Group& g, const double* b, int first, int* best) const {
    double best_value = -std::numeric_limits<double>::infinity();
    const int n = g.size(), m = g.num_alpha();
    *best = first;
    int k = first;
    for (; k + 4 <= m; k += 4) {
      const double* a = g.vec(k);
      double s[4] = {0, 0, 0, 0};
      for (int i = 0; i < n; ++i) {
        const double bi = b[i];
        s[0] += a[i] * bi;
        s[1] += a[n + i] * bi;
        s[2] += a[2 * n + i] * bi;
        s[3] += a[3 * n + i] * bi;
      }
      for (int j = 0; j < 4; ++j) {
        if (s[j] > best_value) {
          best_value = s[j];
          *best = k + j;
        }
      }
    }
    for (; k < m; ++k) {
      const double v = Dot(g.vec(k), b, n);
      if (v > best_value) {
        best_value = v;
        *best = k;
      }
    }
    return best_value;
  }
  // BestVector() at many beliefs (belief j in group group_of(ids[j])), in chunks side by side on
  // options_.threads, each chunk group by group in batches (BestVectorsAt()), beliefs the scan
  // cache has scanning only the newer vectors: the same best vectors and values as one by one,
  // on any thread count. Counts nothing as used; the cache is written after the chunks, in
  // order. False when the deadline passed before every chunk was done (the values are then
  // incomplete).
  template <typename GroupOf>
  bool ScanBeliefs(const std::vector<int>& ids, const std::vector<const double*>& at, std::vector<int>* best,
                   std::vector<double>* value, GroupOf group_of,
                   Clock::time_point deadline = Clock::time_point::max()) {
    best->assign(ids.size(), 0);
    value->assign(ids.size(), -std::numeric_limits<double>::infinity());
    std::vector<std::uint64_t> keys(ids.size(), 0);
    std::vector<char> remember(ids.size(), 0);
    constexpr std::size_t kChunk = 256;
    std::atomic<bool> late{false};
    RunParallel((ids.size() + kChunk - 1) / kChunk, options_.threads, [&](std::size_t chunk) {
      if (late || Late(deadline)) {
        late = true;
        return;
      }
      const std::size_t begin = chunk * kChunk, end = std::min(ids.size(), begin + kChunk);
      std::vector<int> groups(end - begin);
      for (std::size_t j = begin; j < end; ++j) groups[j - begin] = group_of(ids[j]);
      std::vector<std::size_t> scanned;
      CacheScratch scratch;
      ScanThroughCache(at.data() + begin, groups.data(), end - begin, best->data() + begin, value->data() + begin,
                       keys.data() + begin, &scanned, &scratch);
      for (std::size_t u : scanned) remember[begin + u] = 1;
    });
    if (late) return false;
    for (std::size_t j = 0; j < ids.size(); ++j) {
      if (remember[j]) Remember(group_of(ids[j]), keys[j], (*best)[j], (*value)[j]);
    }
    return true;
  }
  // BestVectorFrom(g, b[j], from) at `count` beliefs b[0..count) of one group, bit for bit, in
  // batches of up to 16 (`scratch` holds a batch); touches nothing else, so threads can share
  // it.
  void BestVectorsAt(const Group& g, const double* const* b, int count, int* best, double* value,
                     std::vector<double>* scratch, int from = 0) const {
    const int n = g.size();
    for (int first = 0; first < count;) {
      const int left = count - first;
      if (left == 1) {
        value[first] = BestVectorFrom(g, b[first], from, best + first);
        break;
      }
      const int width = left > 8 ? 16 : left > 4 ? 8 : 4;
      const int take = std::min(left, width);
      scratch->assign(static_cast<std::size_t>(n) * width, 0.0);
      for (int j = 0; j < take; ++j) {
        for (int i = 0; i < n; ++i) (*scratch)[static_cast<std::size_t>(i) * width + j] = b[first + j][i];
      }
      const double* t = scratch->data();
      const int m = g.num_alpha() - from;
      const double* alpha = g.vec(from);
      if (width == 16) ScanColumns<16>(alpha, m, n, t, take, best + first, value + first);
      if (width == 8) ScanColumns<8>(alpha, m, n, t, take, best + first, value + first);
      if (width == 4) ScanColumns<4>(alpha, m, n, t, take, best + first, value + first);
      for (int j = first; j < first + take; ++j) best[j] += from;
      first += take;
    }
  }
  // BestVectorsAt() over runs: entries [u, e) with one group (group[u] == ... == group[e - 1])
  // are scanned together; groups without vectors leave their entries as they are.
  void BestVectorsInRuns(const double* const* at, const int* group, std::size_t count, int* best, double* value,
                         std::vector<double>* scratch) const {
    for (std::size_t u = 0; u < count;) {
      std::size_t e = u;
      while (e < count && group[e] == group[u]) ++e;
      const Group& g = groups_[group[u]];
      if (g.num_alpha() > 0) BestVectorsAt(g, at + u, static_cast<int>(e - u), best + u, value + u, scratch);
      u = e;
    }
  }
  // The scan cache (SolverOptions::scan_cache_entries): per slot the key of a belief, the
  // serial of its best vector and the first serial added after that scan. Direct-mapped: a
  // newer belief takes the slot. A hit is exact: the vectors kept since are in the same order
  // and still below the remembered one there (the first of equals), so only the vectors added
  // since can beat it. (Were two beliefs ever to share a key, the vector found would be a
  // valid plan all the same, only not the best one.)
  static constexpr long kCacheScanRatio = 4;
  struct CacheEntry {
    std::uint64_t key = 0;
    long best_serial = -1;
    long watermark = 0;
    double value = 0;  // the best vector's value at the belief
  };
  std::uint64_t BeliefKey(int gi, const double* b) const {
    std::uint64_t h = 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(gi + 1);
    for (int i = 0, n = groups_[gi].size(); i < n; ++i) {
      std::uint64_t x;
      std::memcpy(&x, b + i, sizeof x);
      h = (h ^ x) * 0xBF58476D1CE4E5B9ull;
      h ^= h >> 31;
    }
    return h;
  }
  // The best vector at b (and its value) when the cache has b; touches nothing. When the
  // remembered vector was dropped since, the older vectors kept are still at most its value
  // there, so a newer vector above that value is the best.
  bool CachedBest(int gi, std::uint64_t key, const double* b, int* best, double* value) const {
    CacheHit hit;
    return CacheLookup(gi, key, &hit) && ScanNewer(groups_[gi], b, hit, best, value);
  }
  // What the cache has for a belief: the index of the first vector added since (`first`), the
  // remembered vector's index (-1: dropped since) and its value there.
  struct CacheHit {
    std::size_t u = 0;  // ScanThroughCache()'s belief
    int first = 0, kept = -1;
    double value = 0;
  };
  bool CacheLookup(int gi, std::uint64_t key, CacheHit* hit) const {
    if (cache_.empty()) return false;
    const CacheEntry& e = cache_[key & cache_mask_];
    if (e.key != key || e.best_serial < 0) return false;
    const Group& g = groups_[gi];
    const auto first = std::lower_bound(g.alpha_serial.begin(), g.alpha_serial.end(), e.watermark);
    const auto it = std::lower_bound(g.alpha_serial.begin(), first, e.best_serial);
    hit->first = static_cast<int>(first - g.alpha_serial.begin());
    hit->kept = it != first && *it == e.best_serial ? static_cast<int>(it - g.alpha_serial.begin()) : -1;
    hit->value = e.value;
    return true;
  }
  // The best vector from a hit and the best of a scan that covered the newer vectors (and
  // perhaps some older ones: those are below the remembered value, or equal to it after it);
  // false when that is not known without a full scan (the remembered vector was dropped and
  // nothing newer beats its value).
  static bool Resolve(const CacheHit& hit, int scan_best, double scan_value, int* best, double* value) {
    if (scan_value > hit.value) {
      *best = scan_best;
      *value = scan_value;
      return true;
    }
    if (hit.kept < 0) return false;
    *best = hit.kept;
    *value = hit.value;
    return true;
  }
  // A hit resolved by a scan of the newer vectors at b alone; false where that is slower than
  // a full scan in a batch (BestVectorsAt(): unless they are few) or does not settle it.
  bool ScanNewer(const Group& g, const double* b, const CacheHit& hit, int* best, double* value) const {
    if (static_cast<long>(g.num_alpha() - hit.first) * kCacheScanRatio > g.num_alpha()) return false;
    int newer_best = hit.first;
    const double newer_value = hit.first < g.num_alpha() ? BestVectorFrom(g, b, hit.first, &newer_best)
                                                         : -std::numeric_limits<double>::infinity();
    return Resolve(hit, newer_best, newer_value, best, value);
  }
  void Remember(int gi, std::uint64_t key, int best, double value) {
    if (cache_.empty()) return;
    const Group& g = groups_[gi];
    cache_[key & cache_mask_] = {key, g.alpha_serial[best], g.next_serial, value};
    if (++cache_writes_ > 2 * cache_.size() && cache_.size() < cache_limit_) ResetCache(4 * cache_.size());
  }
  // Past the deadline, or told to stop (a policy graph pass whose solve ended early).
  bool Late(Clock::time_point deadline) const { return Clock::now() >= deadline || (stop_ && *stop_); }
  // An empty cache of min(size, cache_limit_) slots (a power of two). It starts small and
  // grows (emptied: it is only a cache) as beliefs are written, by a count of writes, so the
  // same solve does the same; a large table up front cost 0.1 s of page faults in a 7-trial
  // solve.
  void ResetCache(std::size_t size) {
    size = std::min(size, cache_limit_);
    cache_.assign(size, CacheEntry{});
    cache_mask_ = size - 1;
    cache_writes_ = 0;
  }
  // Scratch of ScanThroughCache().
  struct CacheScratch {
    std::vector<std::size_t> order;
    std::vector<const double*> at;
    std::vector<int> group, best;
    std::vector<double> value, scan;
    std::vector<CacheHit> hits;
  };
  // The best vectors at at[0..count) (belief u in group group[u]) through the scan cache, read
  // only (threads can share it). Beliefs it has scan only the vectors added since: in batches
  // of up to 16 of one group from the earliest of them where that costs less (a policy graph
  // pass finds most of its beliefs with the same mark, the last pass's), else one by one. The
  // others are scanned in full, in runs of one group. `scanned`: the beliefs scanned (their
  // keys in keys[u]), for Remember().
  void ScanThroughCache(const double* const* at, const int* group, std::size_t count, int* best, double* value,
                        std::uint64_t* keys, std::vector<std::size_t>* scanned, CacheScratch* scratch) const {
    scanned->clear();
    std::vector<std::size_t>& missed = scratch->order;
    missed.clear();
    std::vector<CacheHit>& hits = scratch->hits;
    hits.clear();
    for (std::size_t u = 0; u < count; ++u) {
      const Group& g = groups_[group[u]];
      if (g.num_alpha() == 0) continue;
      keys[u] = BeliefKey(group[u], at[u]);
      CacheHit hit;
      hit.u = u;
      if (!CacheLookup(group[u], keys[u], &hit)) {
        missed.push_back(u);
      } else if (hit.first < g.num_alpha()) {
        hits.push_back(hit);
      } else if (!Resolve(hit, 0, -std::numeric_limits<double>::infinity(), best + u, value + u)) {
        missed.push_back(u);
      }
    }
    std::stable_sort(hits.begin(), hits.end(), [&](const CacheHit& a, const CacheHit& b) {
      return group[a.u] != group[b.u] ? group[a.u] < group[b.u] : a.first < b.first;
    });
    // Costs in single-belief vector scans: a batch of w beliefs costs w / 4 of them per
    // vector (lanes of four), a belief in a full batch m / 4 (kCacheScanRatio).
    int batch_best[16];
    double batch_value[16];
    const double* batch_at[16];
    for (std::size_t i = 0; i < hits.size();) {
      const int gi = group[hits[i].u];
      const Group& g = groups_[gi];
      const long m = g.num_alpha();
      std::size_t j = i;
      while (j < hits.size() && j < i + 16 && group[hits[j].u] == gi) ++j;
      const long take = static_cast<long>(j - i), width = take > 8 ? 16 : take > 4 ? 8 : 4;
      long alone = 0;
      for (std::size_t k = i; k < j; ++k) alone += std::min(m - hits[k].first, m / kCacheScanRatio);
      const bool batch = take > 1 && width / 4 * (m - hits[i].first) <= alone;
      if (batch) {
        for (std::size_t k = i; k < j; ++k) batch_at[k - i] = at[hits[k].u];
        BestVectorsAt(g, batch_at, static_cast<int>(take), batch_best, batch_value, &scratch->scan, hits[i].first);
      }
      for (std::size_t k = i; k < j; ++k) {
        const CacheHit& hit = hits[k];
        const bool settled = batch ? Resolve(hit, batch_best[k - i], batch_value[k - i], best + hit.u, value + hit.u)
                                   : ScanNewer(g, at[hit.u], hit, best + hit.u, value + hit.u);
        (settled ? scanned : &missed)->push_back(hit.u);
      }
      i = j;
    }
    if (!missed.empty()) {
      std::sort(missed.begin(), missed.end(), [&](std::size_t a, std::size_t b) {
        return group[a] != group[b] ? group[a] < group[b] : a < b;
      });
      scratch->at.resize(missed.size());
      scratch->group.resize(missed.size());
      for (std::size_t r = 0; r < missed.size(); ++r) {
        scratch->at[r] = at[missed[r]];
        scratch->group[r] = group[missed[r]];
      }
      scratch->best.assign(missed.size(), 0);
      scratch->value.assign(missed.size(), -std::numeric_limits<double>::infinity());
      BestVectorsInRuns(scratch->at.data(), scratch->group.data(), missed.size(), scratch->best.data(),
                        scratch->value.data(), &scratch->scan);
      for (std::size_t r = 0; r < missed.size(); ++r) {
        best[missed[r]] = scratch->best[r];
        value[missed[r]] = scratch->value[r];
        scanned->push_back(missed[r]);
      }
    }
    std::sort(scanned->begin(), scanned->end());
  }
  // ScanThroughCache(), then the scanned beliefs remembered.
  void BestVectorsCached(const double* const* at, const int* group, std::size_t count, int* best, double* value) {
    cache_keys_.resize(count);
    ScanThroughCache(at, group, count, best, value, cache_keys_.data(), &cache_scanned_, &cache_scratch_);
    for (std::size_t u : cache_scanned_) Remember(group[u], cache_keys_[u], best[u], value[u]);
  }
  // Lower() through the cache.
  double LowerCached(int gi, const double* b) {
    const Group& g = groups_[gi];
    if (g.num_alpha() == 0) return -std::numeric_limits<double>::infinity();
    const std::uint64_t key = BeliefKey(gi, b);
    int best = 0;
    double value = 0;
    if (CachedBest(gi, key, b, &best, &value)) return value;
    value = BestVector(g, b, &best);
    Remember(gi, key, best, value);
    return value;
  }
  // The lower bound at b; with `best`, also the best vector, counted as used (pruning).
  double Lower(const Group& g, const double* b, int* best = nullptr) const {
    int best_k = 0;
    const double value = BestVector(g, b, &best_k);
    if (best) {
      *best = best_k;
      ++g.alpha_uses[best_k];
    }
    return value;
  }
  // Marginals p_i = P(bit i of the local state) of b, into g.marginals; returns sum(b).
  double Marginals(const Group& g, const double* b) const {
    const int n = g.size(), dims = static_cast<int>(g.marginals.size());
    double* p = const_cast<double*>(g.marginals.data());
    std::fill(p, p + dims, 0.0);
    double mass = 0;
    for (int y = 0; y < n; ++y) {
      mass += b[y];
      for (int i = 0; i < dims; ++i) {
        if ((y >> i) & 1) p[i] += b[y];
      }
    }
    if (mass > 0) {
      for (int i = 0; i < dims; ++i) p[i] = std::min(1.0, p[i] / mass);
    }
    return mass;
  }
  // Upper bound; b may be unnormalized (the bound is homogeneous of degree 1). The
  // decomposition bound (N grid lookups) comes first: the sawtooth then only has to beat it,
  // and its points, kept in increasing order of delta, are scanned only while they can.
  double Upper(const Group& g, const double* b) const {
    const int n = g.size();
    double mass = 0;
    if (g.factored || !g.decomposition.empty()) {
      mass = Marginals(g, b);
    } else {
      for (int i = 0; i < n; ++i) mass += b[i];
    }
    if (mass <= 0) return 0.0;
    double decomposition = std::numeric_limits<double>::infinity();
    // Per bit of the local state: P(1) and its log-odds, and both for the complement.
    const int dims = static_cast<int>(g.marginals.size());
    double* odds = odds_.data();  // p, lo, 1 - p, -lo per bit
    for (int i = 0; i < dims; ++i) {
      const double p = g.marginals[i];
      const double lo = p > 0 && p < 1 ? std::log(p / (1 - p)) : 0.0;
      odds[4 * i] = p;
      odds[4 * i + 1] = lo;
      odds[4 * i + 2] = 1 - p;
      odds[4 * i + 3] = -lo;
    }
    for (const DecompositionTerm& term : g.decomposition) {
      const double* o = odds + 4 * term.bit + (term.local0 == 0 ? 0 : 2);
      decomposition = std::min(decomposition, (*grids_)[term.relaxation].EvalOdds(term.group, mass, o[0], o[1]));
    }
    for (const SubsetTerm& term : g.subsets) {
      const ProductGrid& grid = (*product_grids_)[term.relaxation];
      double u;
      if (term.by_bits) {
        double p[kMaxGridDims], lo[kMaxGridDims];
        for (int d = 0; d < static_cast<int>(term.axis_bit.size()); ++d) {
          const double* o = odds + 4 * term.axis_bit[d] + (term.axis_flip[d] ? 2 : 0);
          p[d] = o[0];
          lo[d] = o[1];
        }
        u = grid.EvalOdds(term.group, mass, p, lo);
      } else {
        std::vector<double>& c = projection_;
        c.assign(term.size, 0.0);
        for (int y = 0; y < n; ++y) c[term.local[y]] += b[y];
        u = grid.Eval(term.group, c.data());
      }
      decomposition = std::min(decomposition, u);
    }
    const double base = Dot(g.corner.data(), b, n);
    const double start = std::min(0.0, decomposition - base);
    const double excess = g.factored ? ProductSawtooth(g, mass, start) : Sawtooth(g, b, mass, start);
    return std::min(base + excess, decomposition);
  }
  // min(start, min over points of phi * delta) (<= 0), phi = min_y b(y) / c(y) <= mass. For
  // product beliefs phi = mass * prod_i min over the bit values of p_i(v) / c_i(v), N
  // operations per point instead of 2^N; needs g.marginals of b. Points are sorted by delta
  // (most negative first): once mass * delta >= best no later point can do better.
  double ProductSawtooth(const Group& g, double mass, double start) const {
    const int dims = static_cast<int>(g.marginals.size());
    std::size_t best_point = g.points.size();
    const double best = SawtoothColumns(g.point_columns, dims, g.points.size(), g.marginals.data(), mass, start,
                                        &best_point);
    if (best_point < g.points.size()) ++g.points[best_point].uses;
    return best;
  }
  double Sawtooth(const Group& g, const double* b, double mass, double start) const {
    const int n = g.size();
    double best = start;
    const UpperPoint* best_point = nullptr;
    for (const UpperPoint& pt : g.points) {
      if (mass * pt.delta >= best) break;
      double phi = std::numeric_limits<double>::infinity();
      const double* c = pt.belief.data();
      bool useless = false;
      for (int i = 0; i < n; ++i) {
        if (c[i] > 0) {
          double r = b[i] / c[i];
          if (r < phi) {
            phi = r;
            if (phi * pt.delta >= best) {
              useless = true;
              break;
            }
          }
        }
      }
      if (!useless && phi * pt.delta < best) {
        best = phi * pt.delta;
        best_point = &pt;
      }
    }
    if (best_point) ++best_point->uses;
    return best;
  }
  void SortPoints(Group& g) const {
    std::stable_sort(g.points.begin(), g.points.end(),
                     [](const UpperPoint& a, const UpperPoint& b) { return a.delta < b.delta; });
    IndexPoints(g);
  }
  // g.point_columns from g.points (factored groups).
  void IndexPoints(Group& g) const {
    g.point_columns.clear();
    if (!g.factored) return;
    for (std::size_t k = 0; k < g.points.size(); ++k) InsertColumns(g, k, g.points[k]);
  }
  // Point pt into g.point_columns at position k: its delta and the inverses of its marginals
  // (a huge number for 0, which only makes phi smaller: still valid).
  void InsertColumns(Group& g, std::size_t k, const UpperPoint& pt) const {
    const auto at = static_cast<std::ptrdiff_t>(k);
    const int dims = static_cast<int>(g.marginals.size());
    Marginals(g, pt.belief.data());
    if (g.point_columns.empty()) g.point_columns.assign(1 + 2 * dims, {});
    g.point_columns[0].insert(g.point_columns[0].begin() + at, pt.delta);
    for (int i = 0; i < dims; ++i) {
      const double c = g.marginals[i];
      g.point_columns[1 + 2 * i].insert(g.point_columns[1 + 2 * i].begin() + at, c > 0 ? 1 / c : 1e300);
      g.point_columns[2 + 2 * i].insert(g.point_columns[2 + 2 * i].begin() + at, c < 1 ? 1 / (1 - c) : 1e300);
    }
  }

  struct Backup {
    double lower = -std::numeric_limits<double>::infinity();
    double upper = -std::numeric_limits<double>::infinity();
    int upper_action = 0;  // index into group.actions
    int lower_action = 0;  // index into group.actions
    std::vector<double> alpha;
    int alpha_action = 0;
  };
  // with_lower = false: the upper bound only (no alpha vector), for choosing a trial's action.
  Backup DoBackup(int gi, const std::vector<double>& b, bool with_lower = true);
  // Adds the backup's vector and upper value where they improve the bounds at b; returns the
  // lower bound at b after.
  double Update(int gi, const std::vector<double>& b, const Backup& backup);
  // better_somewhere: v is known to beat every vector of g at some belief (so none dominates
  // it); the check is skipped.
  void AddAlpha(Group& g, const std::vector<double>& v, int action, bool better_somewhere = false);
  void PruneUnused();
  // See SolverOptions::policy_graph_mass.
  void EvaluatePolicyGraph(double min_mass, long max_nodes, Clock::time_point deadline);
  // See SolverOptions::controller_grid_points. Returns the number of vectors added.
  long ControllerLowerBound(Clock::time_point deadline);

  const Pomdp& pomdp_;
  SolverOptions options_;
  double gamma_ = 0.95;
  double scale_ = 1;
  std::vector<int> group_of_, local_;
  std::vector<Group> groups_;
  std::vector<std::vector<char>> group_legal_;
  // Per group and action: it ends the episode from every state of the group (each transition
  // into an absorbing state: zero reward and a self-loop under every legal action), so its
  // vector R(., a) is exact and PruneUnused() keeps it (InitLower()).
  std::vector<std::vector<char>> ends_episode_;
  int root_group_ = 0;
  std::vector<int> factored_dims_;  // per group: N when its beliefs are products, else -1
  // The controller's vectors are in: the policy graph snaps beliefs and goes deeper
  // (SolverOptions::policy_graph_quantum).
  bool graph_quantized_ = false;
  // Per relaxation (unused ones stay empty); set up once, then only read, so a copy of the
  // solver (the policy graph's, in Run()) shares them.
  std::shared_ptr<std::vector<GridBound>> grids_ = std::make_shared<std::vector<GridBound>>();
  std::shared_ptr<std::vector<ProductGrid>> product_grids_ = std::make_shared<std::vector<ProductGrid>>();
  mutable std::vector<double> projection_;         // scratch of Upper()
  mutable std::vector<double> odds_;               // scratch of Upper(): 4 per bit
  std::vector<double> root_belief_;
  // Scratch of DoBackup().
  std::vector<double> taus_, scan_, action_upper_, batch_value_;
  std::vector<std::size_t> branch_offset_;
  std::vector<int> branch_best_, branch_live_, batch_best_, batch_group_, batch_branch_;
  std::vector<int> action_order_, action_first_branch_;
  std::vector<const double*> batch_;
  int scratch_best_ = 0;
  std::vector<CacheEntry> cache_;
  std::uint64_t cache_mask_ = 0;
  std::size_t cache_limit_ = 0, cache_writes_ = 0;
  const std::atomic<bool>* stop_ = nullptr;  // a graph copy's: PendingGraph::stop
  // Product grids stop where no value fell by more than this times scale_ in a sweep; a
  // relaxation's sub-solver gets it from Run() (kTimeLimitedGridTolerance under a time limit
  // only).
  double grid_tolerance_ = 1e-8;
  // Scratch of BestVectorsCached().
  std::vector<std::uint64_t> cache_keys_;
  std::vector<std::size_t> cache_scanned_;
  CacheScratch cache_scratch_;
  std::vector<char> dominated_;  // AddAlpha()'s
};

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
  // Merge until every (group, action, observation) leads into a single group.
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<std::vector<int>> members(S);
    for (int s = 0; s < S; ++s) members[FindRoot(parent, s)].push_back(s);
    for (int r = 0; r < S; ++r) {
      if (members[r].empty()) continue;
      for (int a = 0; a < A; ++a) {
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
  for (bool changed = true; changed;) {
    changed = false;
    if (dims[root_group_] >= 0 && !rank_one(root_belief_, dims[root_group_])) {
      dims[root_group_] = -1;
      changed = true;
    }
    for (int gi = 0; gi < num_groups; ++gi) {
      if (!reachable[gi]) continue;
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
  AppendVector(g, v.data(), action, 1);
}

// Drops vectors that no backup chose since the last prune (SARSOP prunes vectors that are
// best at no sampled belief). Any subset of valid vectors is still a lower bound; the root's
// best vector is kept, so the lower bound at b0 never decreases. The vectors of actions that
// end the episode are kept too: without them the returned policy, where it was sure of the
// answer, took the best plan left instead of reporting (bench N=5: repeating hold in x3 at
// P(y) = 1 until the trial's 500 steps ran out, in 1 trial of 300).
void Solver::PruneUnused() {
  Lower(groups_[root_group_], root_belief_.data(), &scratch_best_);
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    if (g.num_alpha() < std::max(64, 2 * g.alpha_after_prune)) continue;
    KeepVectors(g, [&](int k) { return g.alpha_uses[k] != 0 || ends_episode_[gi][g.alpha_action[k]]; });
    g.alpha_uses.assign(g.num_alpha(), 0);
    g.alpha_after_prune = g.num_alpha();
  }
  // Sawtooth points likewise; the root's bound may rise, but the reported one never does.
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

// The lower bound's greedy policy (the action of the best vector at each belief) on the graph
// of the beliefs it reaches from b0 with a discounted probability of at least min_mass
// (equal beliefs merged); the others are leaves, valued by their best vector. Backups along
// that graph, deepest first and repeated until they settle (a belief may be reached again:
// a positive then a negative observation), give each node the vector of a plan: its action,
// then per observation the plan of the child. Every such vector is a valid lower bound (made
// of valid vectors only); a node keeps the better of its new and its previous vector at its
// belief, so the values only rise. Vectors that beat a node's bound are added.
void Solver::EvaluatePolicyGraph(double min_mass, long max_nodes, Clock::time_point deadline) {
  struct Node {
    int group = 0, action = -1;  // action: index into group.actions; -1: a leaf
    std::size_t belief = 0;      // offset into beliefs
    std::size_t alpha = 0;       // offset into alphas (expanded nodes)
    int alpha_action = 0;        // the first action of the node's plan
    int leaf_vector = 0;         // the best vector at the start (a leaf keeps it)
    bool scanned = false;        // leaf_vector and value set
    bool prescanned = false;     // leaf_vector and value set before expanding, not yet counted
    double mass = 0, value = 0;
    int first_child = 0, num_children = 0;
    // A second plan (policy_graph_lookahead_mass): its action and children.
    int alt_action = -1, alt_first_child = 0, alt_num_children = 0;
  };
  struct Child {
    int node;  // -1: a branch the node's belief cannot take (its vector: the group's first)
    const Branch* branch;
  };
  std::vector<Node> nodes;
  std::vector<double> beliefs, alphas;
  std::vector<Child> children;
  std::unordered_map<std::string, int> index;
  std::string key;
  // A belief snapped to the log-odds lattice (policy_graph_quantum) in the controller's product
  // groups: the product of its snapped marginals (summed here: Marginals(), which also
  // normalizes into the group's scratch, made the bench's N=5 solve slower).
  const double quantum = options_.policy_graph_quantum;
  std::vector<double> snapped, marginal;
  auto snap = [&](int gi, const double* b) {
    const Group& g = groups_[gi];
    const int dims = factored_dims_.empty() ? -1 : factored_dims_[gi];
    if (!graph_quantized_ || quantum <= 0 || dims < options_.controller_min_dims || g.size() != (1 << dims)) return b;
    marginal.assign(dims, 0.0);
    for (int y = 0; y < g.size(); ++y) {
      for (int i = 0; i < dims; ++i) {
        if ((y >> i) & 1) marginal[i] += b[y];
      }
    }
    for (double& p : marginal) {
      if (p <= 0 || p >= 1) continue;
      const double steps = std::clamp(std::round(std::log(p / (1 - p)) / quantum), -40 / quantum, 40 / quantum);
      p = 1 / (1 + std::exp(-steps * quantum));
    }
    snapped.resize(g.size());
    ProductBelief(marginal.data(), dims, snapped.data());
    return static_cast<const double*>(snapped.data());
  };
  auto find_or_add = [&](int gi, const double* b) {
    const int n = groups_[gi].size();
    if (!nodes.empty()) b = snap(gi, b);
    key.assign(reinterpret_cast<const char*>(&gi), sizeof gi);
    for (int i = 0; i < n; ++i) {
      const long long q = std::llround(b[i] * 1e12);
      key.append(reinterpret_cast<const char*>(&q), sizeof q);
    }
    auto [it, inserted] = index.emplace(key, static_cast<int>(nodes.size()));
    if (!inserted) return it->second;
    Node node;
    node.group = gi;
    node.belief = beliefs.size();
    beliefs.insert(beliefs.end(), b, b + n);
    nodes.push_back(node);
    return it->second;
  };
  find_or_add(root_group_, root_belief_.data());
  nodes[0].mass = 1;
  std::vector<int> layer{0};
  // Adds the children of node id under group action `action` (beliefs merged with equal ones)
  // and their masses; new ones go to the next layer. Returns (first child, count); `nodes`
  // may grow, so no references into it.
  std::vector<int> next;
  std::vector<double> tau;
  auto expand = [&](int id, int action) {
    const Group& g = groups_[nodes[id].group];
    const int first_child = static_cast<int>(children.size());
    int num_children = 0;
    for (const Branch& br : g.actions[action].branches) {
      tau.assign(groups_[br.next_group].size(), 0.0);
      double p = 0;
      for (const Entry& e : br.entries) {
        const double w = beliefs[nodes[id].belief + e.from] * e.p;
        tau[e.to] += w;
        p += w;
      }
      ++num_children;
      if (p <= 0) {
        // Still part of the plan for the states outside the belief's support.
        children.push_back({-1, &br});
        continue;
      }
      for (double& x : tau) x /= p;
      const std::size_t before = nodes.size();
      const int child = find_or_add(br.next_group, tau.data());
      children.push_back({child, &br});
      if (child == id) continue;
      nodes[child].mass += nodes[id].mass * p * gamma_;
      if (nodes.size() > before) next.push_back(child);
    }
    return std::pair<int, int>{first_child, num_children};
  };
  std::vector<int> scan_ids;
  std::vector<const double*> scan_beliefs;
  std::vector<int> scan_best;
  std::vector<double> scan_value;
  for (int depth = 0; depth < options_.max_depth && !layer.empty(); ++depth) {
    next.clear();
    // The best vectors of the layer's nodes to expand, side by side (nothing changes the
    // vectors during the expansion, so these are what Lower() would give one by one).
    scan_ids.clear();
    scan_beliefs.clear();
    for (int id : layer) {
      const Node& node = nodes[id];
      if (node.action >= 0 || node.mass < min_mass || groups_[node.group].actions.empty()) continue;
      scan_ids.push_back(id);
      scan_beliefs.push_back(beliefs.data() + node.belief);
    }
    if (!ScanBeliefs(scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; },
                     deadline)) {
      return;  // out of time: nothing added
    }
    for (std::size_t j = 0; j < scan_ids.size(); ++j) {
      Node& node = nodes[scan_ids[j]];
      node.prescanned = true;
      node.leaf_vector = scan_best[j];
      node.value = scan_value[j];
    }
    for (int id : layer) {
      if (nodes[id].action >= 0 || nodes[id].mass < min_mass) continue;
      if (static_cast<long>(nodes.size()) >= max_nodes || Late(deadline)) break;
      const int gi = nodes[id].group;
      const Group& g = groups_[gi];
      if (g.actions.empty() || g.num_alpha() == 0) continue;
      int best = 0;
      if (nodes[id].prescanned) {
        best = nodes[id].leaf_vector;
        ++g.alpha_uses[best];  // as Lower(g, b, &best)
      } else {
        nodes[id].value = Lower(g, beliefs.data() + nodes[id].belief, &best);
      }
      nodes[id].leaf_vector = best;
      nodes[id].scanned = true;
      int action = -1;
      for (std::size_t k = 0; k < g.actions.size(); ++k) {
        if (g.actions[k].action == g.alpha_action[best]) action = static_cast<int>(k);
      }
      if (action < 0) continue;
      nodes[id].action = action;
      std::tie(nodes[id].first_child, nodes[id].num_children) = expand(id, action);
      // A node of large mass also gets the action of a full backup at its belief (one step of
      // lookahead over the vectors), where that differs; the sweeps keep the better plan.
      if (nodes[id].mass >= options_.policy_graph_lookahead_mass) {
        std::vector<double> b(beliefs.begin() + static_cast<std::ptrdiff_t>(nodes[id].belief),
                              beliefs.begin() + static_cast<std::ptrdiff_t>(nodes[id].belief) + g.size());
        const Backup backup = DoBackup(gi, b);
        if (!backup.alpha.empty() && backup.lower_action != action) {
          nodes[id].alt_action = backup.lower_action;
          const auto [first, count] = expand(id, backup.lower_action);
          nodes[id].alt_first_child = first;
          nodes[id].alt_num_children = count;
        }
      }
    }
    layer.swap(next);
  }
  // Start values: every node's best vector (leaves keep theirs), the scans side by side (the
  // same vectors on any thread count), then counted as used in node order. Out of time:
  // nothing added.
  scan_ids.clear();
  scan_beliefs.clear();
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes[k].scanned) continue;
    scan_ids.push_back(static_cast<int>(k));
    scan_beliefs.push_back(beliefs.data() + nodes[k].belief);
  }
  if (!ScanBeliefs(scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; },
                   deadline)) {
    return;
  }
  for (std::size_t j = 0; j < scan_ids.size(); ++j) {
    nodes[scan_ids[j]].value = scan_value[j];
    nodes[scan_ids[j]].leaf_vector = scan_best[j];
  }
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    Node& node = nodes[k];
    const Group& g = groups_[node.group];
    if (g.num_alpha() == 0) {
      node.action = -1;
      node.value = -std::numeric_limits<double>::infinity();
      continue;
    }
    if (!node.scanned) ++g.alpha_uses[node.leaf_vector];
    if (node.action >= 0) {
      node.alpha = alphas.size();
      alphas.insert(alphas.end(), g.vec(node.leaf_vector), g.vec(node.leaf_vector) + g.size());
      node.alpha_action = g.alpha_action[node.leaf_vector];
    }
  }
  auto vector_of = [&](const Node& node) {
    return node.action >= 0 ? alphas.data() + node.alpha : groups_[node.group].vec(node.leaf_vector);
  };
  std::vector<double> alpha;
  for (int sweep = 0; sweep < 1000 && !Late(deadline); ++sweep) {
    double change = 0;
    for (int id = static_cast<int>(nodes.size()) - 1; id >= 0; --id) {
      Node& node = nodes[id];
      if (node.action < 0) continue;
      const Group& g = groups_[node.group];
      for (int option = 0; option < 2; ++option) {
        const int action = option == 0 ? node.action : node.alt_action;
        if (action < 0) break;
        const int first = option == 0 ? node.first_child : node.alt_first_child;
        const int count = option == 0 ? node.num_children : node.alt_num_children;
        const GroupAction& ga = g.actions[action];
        alpha = ga.reward;
        bool valid = true;
        for (int c = first; c < first + count; ++c) {
          const Branch& br = *children[c].branch;
          const double* w = nullptr;
          if (children[c].node < 0) {
            if (groups_[br.next_group].num_alpha() > 0) w = groups_[br.next_group].vec(0);
          } else if (std::isfinite(nodes[children[c].node].value)) {
            w = vector_of(nodes[children[c].node]);
          }
          if (!w) {
            valid = false;
            break;
          }
          for (const Entry& e : br.entries) alpha[e.from] += gamma_ * e.p * w[e.to];
        }
        if (!valid) continue;
        const double* b = beliefs.data() + node.belief;
        const double value = Dot(alpha.data(), b, g.size());
        if (value > node.value) {
          change = std::max(change, value - node.value);
          node.value = value;
          std::copy(alpha.begin(), alpha.end(), alphas.begin() + static_cast<std::ptrdiff_t>(node.alpha));
          node.alpha_action = ga.action;
        }
      }
    }
    if (change <= 1e-9 * scale_) break;
  }
  // The root first, so a pass cut short by the deadline still keeps its bound. The bound at a
  // node is the best of the vectors there before this loop (scanned side by side) and of those
  // this loop has added so far: the same value as a scan of the current set, since a vector
  // AddAlpha() drops is dominated by one it keeps.
  scan_ids.clear();
  scan_beliefs.clear();
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes[k].action < 0) continue;
    scan_ids.push_back(static_cast<int>(k));
    scan_beliefs.push_back(beliefs.data() + nodes[k].belief);
  }
  if (!ScanBeliefs(scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; },
                   deadline)) {
    scan_ids.resize(std::min<std::size_t>(scan_ids.size(), 1));  // out of time: the root only
    scan_beliefs.resize(scan_ids.size());
    ScanBeliefs(scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; });
  }
  // The vectors this loop adds are those from serial start[group] on.
  std::vector<long> start(groups_.size());
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) start[gi] = groups_[gi].next_serial;
  for (std::size_t j = 0; j < scan_ids.size(); ++j) {
    if (j % 64 == 63 && Late(deadline)) return;
    const Node& node = nodes[scan_ids[j]];
    Group& g = groups_[node.group];
    const int n = g.size();
    const double* b = beliefs.data() + node.belief;
    double bound = scan_value[j];
    const int first = static_cast<int>(
        std::lower_bound(g.alpha_serial.begin(), g.alpha_serial.end(), start[node.group]) - g.alpha_serial.begin());
    if (first < g.num_alpha()) {
      int ignored = 0;
      bound = std::max(bound, BestVectorFrom(g, b, first, &ignored));
    }
    if (node.value > bound + 1e-6 * scale_) {
      AddAlpha(g, std::vector<double>(vector_of(node), vector_of(node) + n), node.alpha_action, true);
    }
  }
}

long Solver::ControllerLowerBound(Clock::time_point deadline) {
  const int G = options_.controller_grid_points;
  const int num_groups = static_cast<int>(groups_.size());
  if (G < 3 || factored_dims_.empty()) return 0;
  const int D = factored_dims_[root_group_];
  if (D < options_.controller_min_dims) return 0;
  // Every group b0 reaches: a product group of D bits or a single state with a vector. The
  // sweeps take them farthest from b0 first (breadth first order reversed), so that values
  // flow towards b0 within one sweep.
  std::vector<char> reachable(num_groups, 0);
  std::vector<int> order{root_group_}, product;
  reachable[root_group_] = 1;
  for (std::size_t head = 0; head < order.size(); ++head) {
    const int gi = order[head];
    if (groups_[gi].size() == 1) {
      if (groups_[gi].num_alpha() == 0) return 0;
      continue;
    }
    if (factored_dims_[gi] != D || groups_[gi].num_alpha() == 0) return 0;
    product.push_back(gi);
    for (const GroupAction& ga : groups_[gi].actions) {
      for (const Branch& br : ga.branches) {
        if (!reachable[br.next_group]) {
          reachable[br.next_group] = 1;
          order.push_back(br.next_group);
        }
      }
    }
  }
  std::reverse(product.begin(), product.end());
  // At most 2^22 vertices a group and 2^27 doubles of vectors (N=5: 59049 vertices, 15 MB of
  // vectors a group and as much again for a sweep's copy).
  constexpr int kMaxControllerDims = 22;  // belief_of's array; the vertex limit below allows 13
  if (D > kMaxControllerDims) return 0;
  const int n = 1 << D;
  long V = 1;
  std::vector<long> stride(D);
  for (int i = 0; i < D; ++i) {
    stride[i] = V;
    V *= G;
    if (V > (1L << 22)) return 0;
  }
  if (static_cast<double>(V) * n * static_cast<double>(product.size()) * 2 > static_cast<double>(1L << 27)) return 0;
  const double spacing = options_.controller_spacing;
  std::vector<double> prob(G);
  for (int j = 0; j < G; ++j) prob[j] = 1 / (1 + std::exp(-(j - G / 2) * spacing));
  // Bit i's log-odds under weights l over the local states in grid steps, rounded and
  // clamped to [-G, G] (+-G where one side has no weight).
  auto odds_steps = [&](const double* l, int i) {
    double total = 0, f = 0;
    for (int y = 0; y < n; ++y) {
      total += l[y];
      if ((y >> i) & 1) f += l[y];
    }
    if (f <= 0) return -G;
    if (f >= total) return G;
    return static_cast<int>(std::clamp<long>(std::lround(std::log(f / (total - f)) / spacing), -G, G));
  };
  // Per group action and branch: into a product group, the posterior's shift per axis in grid
  // steps (the likelihood is a product: the ratio of its bit-1 and bit-0 factors); into a single
  // state, that state's best value.
  struct Step {
    std::vector<int> shift;  // per axis; empty: into a single state
    double constant = 0;
  };
  std::vector<std::vector<std::vector<Step>>> steps(num_groups);
  for (int gi : product) {
    const Group& g = groups_[gi];
    steps[gi].resize(g.actions.size());
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (const Branch& br : g.actions[k].branches) {
        Step step;
        const Group& next = groups_[br.next_group];
        if (next.size() == 1) {
          step.constant = -std::numeric_limits<double>::infinity();
          for (int a = 0; a < next.num_alpha(); ++a) step.constant = std::max(step.constant, next.vec(a)[0]);
        } else {
          std::vector<double> l(n, 0.0);
          for (const Entry& e : br.entries) l[e.from] += e.p;
          step.shift.assign(D, 0);
          if (SumInOrder(l.data(), n) > 0) {
            for (int i = 0; i < D; ++i) step.shift[i] = odds_steps(l.data(), i);
          }
        }
        steps[gi][k].push_back(std::move(step));
      }
    }
  }
  // A vertex's grid index per axis (its digits), its belief, and its successor under a shift.
  auto digits_of = [&](long v, int* j) {
    for (int i = 0; i < D; ++i) j[i] = static_cast<int>((v / stride[i]) % G);
  };
  auto belief_of = [&](const int* j, double* b) {
    double p[kMaxControllerDims];
    for (int i = 0; i < D; ++i) p[i] = prob[j[i]];
    ProductBelief(p, D, b);
  };
  auto successor = [&](const int* j, const std::vector<int>& shift) {
    long u = 0;
    for (int i = 0; i < D; ++i) u += std::clamp(j[i] + shift[i], 0, G - 1) * stride[i];
    return u;
  };
  // The vertex of b0 (its marginals' nearest) and the vertices any plan can reach from it
  // (On-RAL: of the first group, b0's only; nearly all of the others), in order.
  long root = 0;
  for (int i = 0; i < D; ++i) root += std::clamp(odds_steps(root_belief_.data(), i) + G / 2, 0, G - 1) * stride[i];
  std::vector<std::vector<char>> seen(num_groups);
  std::vector<std::vector<long>> live(num_groups);
  for (int gi : product) seen[gi].assign(V, 0);
  std::vector<std::pair<int, long>> queue{{root_group_, root}};
  std::vector<int> digits(D);
  seen[root_group_][root] = 1;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    if (head % 4096 == 4095 && Late(deadline)) return 0;
    const auto [gi, v] = queue[head];
    live[gi].push_back(v);
    digits_of(v, digits.data());
    for (std::size_t k = 0; k < groups_[gi].actions.size(); ++k) {
      for (std::size_t r = 0; r < steps[gi][k].size(); ++r) {
        if (steps[gi][k][r].shift.empty()) continue;
        const int next = groups_[gi].actions[k].branches[r].next_group;
        const long u = successor(digits.data(), steps[gi][k][r].shift);
        if (!seen[next][u]) {
          seen[next][u] = 1;
          queue.push_back({next, u});
        }
      }
    }
  }
  seen.clear();
  queue.clear();
  for (int gi : product) std::sort(live[gi].begin(), live[gi].end());
  // Start: each vertex's best vector of its group (a plan already). The sweeps take each
  // group's live vertices in 64 chunks.
  std::vector<std::vector<double>> value(num_groups);
  std::vector<std::vector<int>> plan(num_groups);  // per vertex: index into group.actions, -1: its start vector
  std::vector<std::vector<int>> start_action(num_groups);
  const int threads = ParallelThreads(64, options_.threads);
  auto chunk_of = [&](int gi, std::size_t c) {
    const std::size_t count = live[gi].size(), size = (count + 63) / 64;
    return std::pair<std::size_t, std::size_t>{std::min(count, c * size), std::min(count, (c + 1) * size)};
  };
  // Out of time (checked per chunk, so the time limit holds at N=5 too): dropped.
  std::atomic<bool> late{false};
  for (int gi : product) {
    const Group& g = groups_[gi];
    value[gi].resize(static_cast<std::size_t>(V) * n);
    plan[gi].assign(V, -1);
    start_action[gi].resize(V);
    RunParallel(64, threads, [&](std::size_t c) {
      if (Late(deadline)) {
        late = true;
        return;
      }
      std::vector<double> b(n);
      std::vector<int> j(D);
      const auto [first, last] = chunk_of(gi, c);
      for (std::size_t at = first; at < last; ++at) {
        const long v = live[gi][at];
        digits_of(v, j.data());
        belief_of(j.data(), b.data());
        int best = 0;
        double best_value = -std::numeric_limits<double>::infinity();
        for (int k = 0; k < g.num_alpha(); ++k) {
          const double x = Dot(g.vec(k), b.data(), n);
          if (x > best_value) best_value = x, best = k;
        }
        std::copy(g.vec(best), g.vec(best) + n, value[gi].begin() + v * n);
        start_action[gi][v] = g.alpha_action[best];
      }
    });
  }
  if (late) return 0;
  // Value iteration: groups in order, each from the others' latest values and its own last
  // ones, so the result is the same on any number of threads.
  const double eps = 1e-9 * scale_;
  std::vector<double> next_value;
  // A controller cut short is a weak bound that only slows the scans: it is dropped where
  // its first sweep says kMinSweeps would not fit in its time (the N=5 model settles in about 10
  // sweeps of 0.6 s on two cores), or where the values still rose by more than 1e-4 * scale
  // in the last sweep.
  constexpr int kMinSweeps = 6;
  const auto begin = Clock::now();
  bool settled = false;
  for (int sweep = 0; sweep < 100000 && !Late(deadline); ++sweep) {
    std::atomic<long> changed{0};
    std::vector<double> rise(64, 0.0);  // per chunk: the largest rise of a vertex's value
    for (int gi : product) {
      const Group& g = groups_[gi];
      next_value = value[gi];
      RunParallel(64, threads, [&](std::size_t c) {
        if (Late(deadline)) {  // the chunk keeps its last vectors (valid, but not settled)
          late = true;
          return;
        }
        std::vector<double> b(n), candidate(n);
        std::vector<int> j(D);
        long local = 0;
        const auto [first, last] = chunk_of(gi, c);
        if (first == last) return;
        const long low = live[gi][first], high = live[gi][last - 1];
        for (std::size_t at = first; at < last; ++at) {
          const long v = live[gi][at];
          digits_of(v, j.data());
          belief_of(j.data(), b.data());
          double* current = next_value.data() + v * n;
          const double before = Dot(current, b.data(), n);
          double best = before;
          for (std::size_t k = 0; k < g.actions.size(); ++k) {
            const GroupAction& ga = g.actions[k];
            std::copy(ga.reward.begin(), ga.reward.end(), candidate.begin());
            for (std::size_t r = 0; r < ga.branches.size(); ++r) {
              const Branch& br = ga.branches[r];
              const Step& step = steps[gi][k][r];
              if (step.shift.empty()) {
                for (const Entry& e : br.entries) candidate[e.from] += gamma_ * e.p * step.constant;
                continue;
              }
              // Within the group, the chunk's own vertices from this sweep (Gauss-Seidel), the
              // others' from the last: the same on any number of threads.
              const long u = successor(j.data(), step.shift);
              const bool own = br.next_group == gi && u >= low && u <= high;
              const double* w = (own ? next_value : value[br.next_group]).data() + u * n;
              for (const Entry& e : br.entries) candidate[e.from] += gamma_ * e.p * w[e.to];
            }
            const double x = Dot(candidate.data(), b.data(), n);
            if (x > best + eps) {
              best = x;
              std::copy(candidate.begin(), candidate.end(), current);
              plan[gi][v] = static_cast<int>(k);
              ++local;
            }
          }
          rise[c] = std::max(rise[c], best - before);
        }
        changed += local;
      });
      value[gi].swap(next_value);
    }
    // Every iterate is a valid bound; stop where the values hardly move any more.
    const double largest_rise = *std::max_element(rise.begin(), rise.end());
    // Cut short by the time limit: its vectors are valid, and whether it settled is the last
    // whole sweep's say.
    if (late) break;
    settled = changed == 0 || largest_rise <= 1e-4 * scale_;
    if (changed == 0 || largest_rise <= 1e-6 * scale_) break;
    if (sweep == 0 && Clock::now() + (Clock::now() - begin) * (kMinSweeps - 1) > deadline) break;
  }
  if (!settled) return 0;
  // The nodes b0 reaches (its marginals' nearest vertex first), by discounted probability
  // under the nodes' plans at their own beliefs.
  std::vector<std::vector<double>> occupancy(num_groups), layer(num_groups), next_layer(num_groups);
  for (int gi : product) {
    occupancy[gi].assign(V, 0.0);
    layer[gi].assign(V, 0.0);
    next_layer[gi].assign(V, 0.0);
  }
  layer[root_group_][root] = 1;
  const double cutoff = 0.01 * options_.controller_export_mass;
  std::vector<double> b(n);
  for (int depth = 0; depth < options_.max_depth; ++depth) {
    bool any = false;
    for (int gi : product) {
      for (long v = 0; v < V; ++v) {
        const double mass = layer[gi][v];
        if (mass < cutoff) continue;
        occupancy[gi][v] += mass;
        const int k = plan[gi][v];
        if (k < 0) continue;  // its start vector's plan: not followed
        any = true;
        digits_of(v, digits.data());
        belief_of(digits.data(), b.data());
        const GroupAction& ga = groups_[gi].actions[k];
        for (std::size_t r = 0; r < ga.branches.size(); ++r) {
          const Step& step = steps[gi][k][r];
          if (step.shift.empty()) continue;
          double p = 0;
          for (const Entry& e : ga.branches[r].entries) p += b[e.from] * e.p;
          next_layer[ga.branches[r].next_group][successor(digits.data(), step.shift)] += gamma_ * p * mass;
        }
      }
    }
    for (int gi : product) {
      layer[gi].swap(next_layer[gi]);
      std::fill(next_layer[gi].begin(), next_layer[gi].end(), 0.0);
    }
    if (!any) break;
  }
  struct Pick {
    double mass;
    int group;
    long vertex;
  };
  std::vector<Pick> picks;
  for (int gi : product) {
    for (long v = 0; v < V; ++v) {
      if (occupancy[gi][v] >= options_.controller_export_mass) picks.push_back({occupancy[gi][v], gi, v});
    }
  }
  std::sort(picks.begin(), picks.end(), [](const Pick& a, const Pick& b) {
    if (a.mass != b.mass) return a.mass > b.mass;
    return a.group != b.group ? a.group < b.group : a.vertex < b.vertex;
  });
  if (static_cast<long>(picks.size()) > options_.controller_max_vectors) picks.resize(options_.controller_max_vectors);
  for (const Pick& pick : picks) {
    Group& g = groups_[pick.group];
    const int k = plan[pick.group][pick.vertex];
    const int action = k < 0 ? start_action[pick.group][pick.vertex] : g.actions[k].action;
    AppendVector(g, value[pick.group].data() + pick.vertex * n, action, 1);
  }
  for (int gi : product) groups_[gi].alpha_after_prune = groups_[gi].num_alpha();
  return static_cast<long>(picks.size());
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
  ends_episode_.assign(groups_.size(), std::vector<char>(A, 0));
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    for (int a = 0; a < A; ++a) {
      bool ends = group_legal_[gi][a] != 0;
      for (int s : groups_[gi].states) {
        if (absorbing[s]) ends = false;  // staying in an absorbing state ends nothing
        for (const Transition& t : pomdp_.transitions(a, s)) ends = ends && absorbing[t.state];
      }
      ends_episode_[gi][a] = ends;
    }
  }
  // Blind policy "repeat a while legal (then anything)": a valid lower bound per action (for
  // an action that ends the episode, its exact value). An absorbing state is worth 0 whatever
  // is done there.
  for (int a = 0; a < A; ++a) {
    std::vector<double> v(S, worst), next(S);
    for (int s = 0; s < S; ++s) {
      if (absorbing[s]) v[s] = 0;
    }
    for (int iteration = 0; iteration < 100000; ++iteration) {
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
  // MDP value iteration from above: each iterate is an upper bound.
  std::vector<double> v(S), next(S);
  for (int s = 0; s < S; ++s) v[s] = absorbing[s] ? 0.0 : max_reward / (1 - gamma_);
  for (int iteration = 0; iteration < 100000; ++iteration) {
    double change = 0;
    for (int s = 0; s < S; ++s) {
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
  const auto deadline = Clock::now() + std::chrono::duration<double>(0.2 * options_.max_seconds);
  for (int iteration = 0; iteration < 100000 && Clock::now() < deadline; ++iteration) {
    double change = 0;
    auto updated = q;
    for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
      Group& g = groups_[gi];
      for (std::size_t k = 0; k < g.actions.size(); ++k) {
        const GroupAction& ga = g.actions[k];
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
  Solver sub(q, sub_options);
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
  for (int s = 0; s < S; ++s) {
    const int t = r.state_map[s];
    for (int a = 0; a < A; ++a) {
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
  // A grid half as fine first: its bound at the vertices starts this one near its values (from
  // the chord of the corners a fine grid needs 30-40 sweeps, from the coarse grid's bound ~20).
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
      v = {g.corner[0]};
      continue;
    }
    MultilinearOnGrid(g.corner, prob, dims, &v, &scratch);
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
      v = {g.corner[0]};
    } else {
      v.resize(points + 2);
      for (int j = 0; j < points + 2; ++j) {
        v[j] = (1 - grid->probability[j]) * g.corner[0] + grid->probability[j] * g.corner[1];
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
  for (std::size_t k = 0, c = 0; k < g.actions.size(); ++k) {
    const GroupAction& ga = g.actions[k];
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
      ++groups_[batch_group_[u]].alpha_uses[batch_best_[u]];  // as Lower(next, tau, &best)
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
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  if (options_.scan_cache_entries > 0) {
    cache_limit_ = 1;
    while (cache_limit_ < static_cast<std::size_t>(options_.scan_cache_entries)) cache_limit_ *= 2;
    ResetCache(4096);
  }
  InitLower();
  InitUpper();
  SolverResult result;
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
    result.controller_vectors = ControllerLowerBound(
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(options_.controller_seconds_fraction * options_.max_seconds)));
    graph_quantized_ = result.controller_vectors > 0;
  }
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
  const auto deadline =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.max_seconds));
  // The policy graph runs on a copy of the solver taken at the start of a pass (vectors,
  // points; the grids shared), on a thread of its own where there are two, while the trials
  // go on; its vectors (and the uses of the vectors it chose, for pruning) are merged at the
  // end of the pass. With an iteration limit the passes start at the trials of the schedule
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
    for (Group& g : copy.groups_) {
      std::fill(g.alpha_uses.begin(), g.alpha_uses.end(), 0);
      pending->serials.push_back(g.next_serial);
    }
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
    // graph's vectors come last with new serials; the copy's uses are added to main's.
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
        if (j == c.num_alpha() || c.alpha_serial[j] != serial) return false;
        g.alpha_uses[k] += c.alpha_uses[j];
        return true;
      });
      const int first_added = static_cast<int>(
          std::lower_bound(c.alpha_serial.begin(), c.alpha_serial.end(), snapshot) - c.alpha_serial.begin());
      for (int k = first_added; k < c.num_alpha(); ++k) AppendVector(g, c.vec(k), c.alpha_action[k], c.alpha_uses[k]);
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
    if (elapsed() >= options_.max_seconds) {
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
      if (width <= threshold || elapsed() >= options_.max_seconds) break;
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

}  // namespace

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
  Solver solver(pomdp, options);
  return solver.Run(callback);
}

}  // namespace onral::plan
