// The solver's inner loops on plain arrays: vector scans, the dominance test, the factored
// sawtooth and the product grids' axis passes. Each gives the bits of the plain loop it
// replaces (tests/plan/solver/kernels_test.cc checks it): lanes are GCC / Clang vector
// extensions of kWidth doubles; on x86-64 with AVX2 (checked at run time) lanes of four, else
// of two (SSE2). AVX2 brings no fused multiply-add, so the bits are the same on every machine.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace onral::plan::solver_internal {

inline double Dot(const double* a, const double* b, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

// v[0] + ... + v[n-1] left to right, and the largest entry. Rounding is monotone, so where
// v >= w entry by entry both are at least w's: the dominance test reads them first.
inline double SumInOrder(const double* v, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += v[i];
  return s;
}
inline double Largest(const double* v, int n) { return *std::max_element(v, v + n); }

// The product belief over the 2^dims local states of per-bit probabilities p (bit i of y set:
// p[i], else 1 - p[i]), each entry's factors multiplied in the order of the bits.
inline void ProductBelief(const double* p, int dims, double* b) {
  b[0] = 1;
  for (int i = 0, count = 1; i < dims; ++i, count *= 2) {
    for (int y = 0; y < count; ++y) {
      b[count + y] = b[y] * p[i];
      b[y] *= 1 - p[i];
    }
  }
}

// Marginals p[i] = P(bit i of the local state) of b (n = 2^k entries, dims <= k bits), each
// the sum over the states in order divided by the mass (at most 1); returns the mass sum(b).
inline double ProductMarginals(const double* b, int n, int dims, double* p) {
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

// The best of m vectors (n values each, contiguous) at up to kB beliefs given as columns
// (t[i * kB + j]: belief j at state i): best[j], value[j] as a scan with Dot() would give, bit
// for bit (each sum a multiply then an add per state, in state order, from 0; the first of
// equals). Instantiated for kB = 4, 8 and 16.
template <int kB>
void ScanColumns(const double* alpha, int m, int n, const double* t, int count, int* best,
                 double* value);

// dominated[k] = 1 where v >= w_k entry by entry, for the m vectors w_k (n values each,
// contiguous; sums[k] and largest[k] theirs, v_sum and v_largest v's); returns how many. A
// vector whose sum or largest entry is above v's is not (most of them); the others are
// compared without branches, kWidth entries at a time: a test that stops at the first entry
// where w_k > v mispredicts where it stops. Comparisons are exact: the same on every machine.
int Dominated(const double* v, double v_sum, double v_largest, const double* alpha,
              const double* sums, const double* largest, int m, int n, char* dominated);

// The factored sawtooth over points in columns (column 0: delta < 0, increasing; column
// 1 + 2i / 2 + 2i: 1 / c_i and 1 / (1 - c_i) of each point's marginals c), at marginals p and
// mass: min(start, min over points of phi * delta), phi = mass * prod_i min(p_i / c_i,
// (1 - p_i) / (1 - c_i)); *best_point the point that gave it (else unchanged). The scan stops
// at the first point with mass * delta >= best. kWidth points at a time, each product in the
// order of i; a point is taken where every partial product times delta is below the best so
// far, in point order: the choice (and the bits) of a scan that stops a point's product as
// soon as it cannot win, one point at a time.
double SawtoothColumns(const std::vector<std::vector<double>>& columns, int dims, std::size_t count,
                       const double* p, double mass, double start, std::size_t* best_point);

// A sparse matrix along one axis of a tensor grid: `width` entries a row, row j's columns and
// values at j * width.
struct AxisOperator {
  int width = 0;  // entries per row
  std::vector<int> column;
  std::vector<double> value;
};

// out = A applied along axis d of in (side^dims values, axis d of stride `inner`).
void ApplyAlongAxis(const AxisOperator& op, int side, int inner, int vertices, const double* in,
                    double* out);

// sum_y c[y] b_v(y) at every vertex v of a tensor grid (b_v the product belief of the grid
// probabilities `prob` along each axis; bit d of y is axis d, bit 0 fastest), axis by axis:
// (2, .., 2) -> (side, 2, .., 2) -> ... -> (side, .., side). Into *out, with *scratch (both
// reused: no allocation when large enough).
void MultilinearOnGrid(const std::vector<double>& c, const std::vector<double>& prob, int dims,
                       std::vector<double>* out, std::vector<double>* scratch);

}  // namespace onral::plan::solver_internal
