// The solver's kernels against the plain loops they replace: the same answers, bit for bit
// where the solver relies on it (the scans, the dominance test, the sawtooth, the axis passes).
#include "plan/solver/kernels.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

namespace onral::plan::solver_internal {
namespace {

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Entries on a coarse lattice, so that equal sums (and ties between vectors) happen.
std::vector<double> Lattice(std::mt19937_64& rng, std::size_t count, int levels) {
  std::uniform_int_distribution<int> level(-levels, levels);
  std::vector<double> v(count);
  for (double& x : v) x = 0.25 * level(rng);
  return v;
}

template <int kB>
void CheckScan(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0, 1);
  for (int n : {1, 3, 32, 33}) {
    for (int m : {1, 2, 3, 7, 40}) {
      for (int count = 1; count <= kB; count += (count < 4 ? 1 : 3)) {
        std::vector<double> alpha = Lattice(rng, static_cast<std::size_t>(m) * n, 4);
        if (m >= 3) std::copy(alpha.begin(), alpha.begin() + n, alpha.begin() + 2 * n);  // a tie
        std::vector<double> t(static_cast<std::size_t>(n) * kB, 0.0);
        std::vector<std::vector<double>> beliefs(count, std::vector<double>(n));
        for (int j = 0; j < count; ++j) {
          for (int i = 0; i < n; ++i) beliefs[j][i] = (j % 3 == 0) ? 1.0 / n : uniform(rng);
          for (int i = 0; i < n; ++i) t[static_cast<std::size_t>(i) * kB + j] = beliefs[j][i];
        }
        std::vector<int> best(kB, -1);
        std::vector<double> value(kB, 0.0);
        ScanColumns<kB>(alpha.data(), m, n, t.data(), count, best.data(), value.data());
        for (int j = 0; j < count; ++j) {
          int want = 0;
          double top = Dot(alpha.data(), beliefs[j].data(), n);
          for (int k = 1; k < m; ++k) {
            const double d =
                Dot(alpha.data() + static_cast<std::size_t>(k) * n, beliefs[j].data(), n);
            if (d > top) top = d, want = k;  // the first of equals
          }
          ASSERT_EQ(best[j], want) << "kB " << kB << " n " << n << " m " << m << " belief " << j;
          ASSERT_TRUE(SameBits(value[j], top)) << value[j] << " against " << top;
        }
      }
    }
  }
}

TEST(SolverKernels, ScanColumnsIsAScanWithDotInOrder) {
  std::mt19937_64 rng(11);
  CheckScan<4>(rng);
  CheckScan<8>(rng);
  CheckScan<16>(rng);
}

TEST(SolverKernels, DominatedIsTheEntryByEntryTest) {
  std::mt19937_64 rng(12);
  long found = 0;
  for (int n : {1, 2, 5, 32, 35}) {
    for (int m : {1, 4, 9, 64}) {
      for (int round = 0; round < 20; ++round) {
        std::vector<double> alpha = Lattice(rng, static_cast<std::size_t>(m) * n, 2);
        std::vector<double> v = Lattice(rng, n, 2);
        for (double& x : v) x += 0.5;  // above most vectors somewhere, so some are dominated
        if (round % 4 == 0) std::copy(v.begin(), v.end(), alpha.begin());  // equal: dominated
        std::vector<double> sums(m), largest(m);
        for (int k = 0; k < m; ++k) {
          sums[k] = SumInOrder(alpha.data() + static_cast<std::size_t>(k) * n, n);
          largest[k] = Largest(alpha.data() + static_cast<std::size_t>(k) * n, n);
        }
        std::vector<char> dominated(m, 7);
        const int count =
            Dominated(v.data(), SumInOrder(v.data(), n), Largest(v.data(), n), alpha.data(),
                      sums.data(), largest.data(), m, n, dominated.data());
        int want_count = 0;
        for (int k = 0; k < m; ++k) {
          bool want = true;
          for (int i = 0; i < n; ++i)
            want = want && v[i] >= alpha[static_cast<std::size_t>(k) * n + i];
          want_count += want;
          ASSERT_EQ(dominated[k] != 0, want) << "n " << n << " m " << m << " vector " << k;
        }
        ASSERT_EQ(count, want_count);
        found += count;
      }
    }
  }
  EXPECT_GT(found, 100);  // the test saw dominated vectors, not only the quick rejections
}

// The scan SawtoothColumns() stands for: one point at a time, each product in the order of the
// bits, a point taken where every partial product times delta is below the best so far, the
// scan stopped at the first point with mass * delta >= best.
double SawtoothOneByOne(const std::vector<std::vector<double>>& columns, int dims,
                        std::size_t count, const double* p, double mass, double start,
                        std::size_t* best_point) {
  double best = start;
  for (std::size_t j = 0; j < count; ++j) {
    const double delta = columns[0][j];
    if (mass * delta >= best) break;
    double f = mass, top = mass * delta;
    for (int i = 0; i < dims; ++i) {
      f *= std::min(p[i] * columns[1 + 2 * i][j], (1 - p[i]) * columns[2 + 2 * i][j]);
      top = std::max(top, f * delta);
    }
    if (top < best) best = f * delta, *best_point = j;
  }
  return best;
}

TEST(SolverKernels, SawtoothColumnsIsTheScanOnePointAtATime) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> uniform(0.02, 0.98);
  int taken = 0;
  for (int dims : {1, 4, 5}) {
    for (std::size_t count : {1, 2, 3, 4, 5, 8, 13, 64}) {
      for (int round = 0; round < 10; ++round) {
        std::vector<std::vector<double>> columns(1 + 2 * dims, std::vector<double>(count));
        std::vector<double> delta(count);
        for (double& d : delta) d = -20 * uniform(rng);
        std::sort(delta.begin(), delta.end());  // most negative first
        columns[0] = delta;
        for (int i = 0; i < dims; ++i) {
          for (std::size_t j = 0; j < count; ++j) {
            const double c = uniform(rng);
            columns[1 + 2 * i][j] = 1 / c;
            columns[2 + 2 * i][j] = 1 / (1 - c);
          }
        }
        std::vector<double> p(dims);
        for (double& x : p) x = uniform(rng);
        const double mass = 0.5 + uniform(rng), start = round % 2 == 0 ? 0.0 : -2.0;
        std::size_t got_point = count + 1, want_point = count + 1;
        const double got = SawtoothColumns(columns, dims, count, p.data(), mass, start, &got_point);
        const double want =
            SawtoothOneByOne(columns, dims, count, p.data(), mass, start, &want_point);
        ASSERT_TRUE(SameBits(got, want))
            << got << " against " << want << " (dims " << dims << ", " << count << " points)";
        ASSERT_EQ(got_point, want_point);
        taken += want_point <= count;
      }
    }
  }
  EXPECT_GT(taken, 50);  // points did give the bound, not only the start
}

TEST(SolverKernels, ApplyAlongAxisIsTheSumOverEachRow) {
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> uniform(-1, 1);
  for (int side : {3, 6}) {
    for (int width : {2, 4, 5}) {
      for (int dims = 1; dims <= 4; ++dims) {
        int vertices = 1;
        for (int d = 0; d < dims; ++d) vertices *= side;
        std::vector<double> in(vertices);
        for (double& x : in) x = uniform(rng);
        for (int d = 0, inner = 1; d < dims; ++d, inner *= side) {
          AxisOperator op;
          op.width = width;
          std::uniform_int_distribution<int> column(0, side - 1);
          for (int e = 0; e < side * width; ++e) {
            op.column.push_back(column(rng));
            op.value.push_back(uniform(rng));
          }
          std::vector<double> out(vertices, 99.0);
          ApplyAlongAxis(op, side, inner, vertices, in.data(), out.data());
          for (int v = 0; v < vertices; ++v) {
            const int j = (v / inner) % side, base = v - j * inner;
            double want = 0;
            for (int e = j * width; e < (j + 1) * width; ++e)
              want += op.value[e] * in[base + op.column[e] * inner];
            ASSERT_EQ(out[v], want)
                << "side " << side << ", width " << width << ", axis " << d << ", vertex " << v;
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace onral::plan::solver_internal
