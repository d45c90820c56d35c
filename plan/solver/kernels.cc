// The solver's kernels (kernels.h says what each gives).
#include "plan/solver/kernels.h"

#include <cstring>
#include <limits>
#include <type_traits>

namespace onral::plan::solver_internal {

namespace {

// ScanColumns() (kernels.h says what it gives): lanes of kWidth doubles, GCC / Clang
// vector extensions.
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
__attribute__((always_inline)) inline void ScanColumnsBody(const double* alpha, int m, int n,
                                                           const double* t, int count, int* best,
                                                           double* value) {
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
  auto sums = [&](const double* a, auto vectors, Lanes(*acc)[kL]) {
    constexpr int kV = decltype(vectors)::value;
    for (int v = 0; v < kV; ++v) {
      for (int l = 0; l < kL; ++l) acc[v][l] = Lanes{};
    }
    for (int i = 0; i < n; ++i) {
      // Entry i of each vector in every lane (x - 0 is x, bit for bit; no array of lanes filled
      // lane by lane, which GCC 12 takes for a read of uninitialised lanes).
      const Lanes a0 = a[i] - Lanes{};
      Lanes a1 = a0;
      if constexpr (kV == 2) a1 = a[static_cast<std::size_t>(n) + i] - Lanes{};
      const double* row = t + static_cast<std::size_t>(i) * kB;
      for (int l = 0; l < kL; ++l) {
        Lanes r;
        std::memcpy(&r, row + kWidth * l, sizeof r);
        acc[0][l] += a0 * r;
        if constexpr (kV == 2) acc[1][l] += a1 * r;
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
void ScanColumnsSse2(const double* alpha, int m, int n, const double* t, int count, int* best,
                     double* value) {
  ScanColumnsBody<kB, 2>(alpha, m, n, t, count, best, value);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
template <int kB>
__attribute__((target("avx2"))) void ScanColumnsAvx2(const double* alpha, int m, int n,
                                                     const double* t, int count, int* best,
                                                     double* value) {
  ScanColumnsBody<kB, 4>(alpha, m, n, t, count, best, value);
}
bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}
#endif

}  // namespace

template <int kB>
void ScanColumns(const double* alpha, int m, int n, const double* t, int count, int* best,
                 double* value) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (kB >= 4 && HasAvx2()) {
    ScanColumnsAvx2<kB>(alpha, m, n, t, count, best, value);
    return;
  }
#endif
  ScanColumnsSse2<kB>(alpha, m, n, t, count, best, value);
}
template void ScanColumns<4>(const double*, int, int, const double*, int, int*, double*);
template void ScanColumns<8>(const double*, int, int, const double*, int, int*, double*);
template void ScanColumns<16>(const double*, int, int, const double*, int, int*, double*);

namespace {

// Dominated() (kernels.h), kWidth entries at a time without branches.
template <int kWidth>
__attribute__((always_inline)) inline int DominatedBody(const double* v, double v_sum,
                                                        double v_largest, const double* alpha,
                                                        const double* sums, const double* largest,
                                                        int m, int n, char* dominated) {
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

int DominatedSse2(const double* v, double v_sum, double v_largest, const double* alpha,
                  const double* sums, const double* largest, int m, int n, char* dominated) {
  return DominatedBody<2>(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx2"))) int DominatedAvx2(const double* v, double v_sum, double v_largest,
                                                  const double* alpha, const double* sums,
                                                  const double* largest, int m, int n,
                                                  char* dominated) {
  return DominatedBody<4>(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
}
#endif

}  // namespace

int Dominated(const double* v, double v_sum, double v_largest, const double* alpha,
              const double* sums, const double* largest, int m, int n, char* dominated) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (HasAvx2()) return DominatedAvx2(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
#endif
  return DominatedSse2(v, v_sum, v_largest, alpha, sums, largest, m, n, dominated);
}

namespace {

// SawtoothColumns() (kernels.h), kWidth points at a time.
template <int kWidth>
__attribute__((always_inline)) inline double SawtoothBody(
    const std::vector<std::vector<double>>& columns, int dims, std::size_t count, const double* p,
    double mass, double start, std::size_t* best_point) {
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

double SawtoothSse2(const std::vector<std::vector<double>>& columns, int dims, std::size_t count,
                    const double* p, double mass, double start, std::size_t* best_point) {
  return SawtoothBody<2>(columns, dims, count, p, mass, start, best_point);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx2"))) double SawtoothAvx2(const std::vector<std::vector<double>>& columns,
                                                    int dims, std::size_t count, const double* p,
                                                    double mass, double start,
                                                    std::size_t* best_point) {
  return SawtoothBody<4>(columns, dims, count, p, mass, start, best_point);
}
#endif

}  // namespace

double SawtoothColumns(const std::vector<std::vector<double>>& columns, int dims, std::size_t count,
                       const double* p, double mass, double start, std::size_t* best_point) {
  if (count == 0) return start;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (HasAvx2()) return SawtoothAvx2(columns, dims, count, p, mass, start, best_point);
#endif
  return SawtoothSse2(columns, dims, count, p, mass, start, best_point);
}

// ApplyAlongAxis(): on x86-64 also compiled for AVX2 (lanes of four instead of two, chosen at
// run time; no fused multiply-add, so the same bits).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target_clones("avx2", "default")))
#endif
void ApplyAlongAxis(const AxisOperator& op, int side, int inner, int vertices, const double* in,
                    double* out) {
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

}  // namespace onral::plan::solver_internal
