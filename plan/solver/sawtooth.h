// A group's sawtooth upper bound: values at the corners (the fast informed bound at first)
// and points (belief, value) below them; the bound at b is the corners' plane plus the most
// negative excess that one point's value, scaled to fit under b, gives. Homogeneous of degree
// 1: b may be unnormalised.
#pragma once

#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

#include "plan/solver/kernels.h"

namespace onral::plan::solver_internal {

struct UpperPoint {
  std::vector<double> belief;
  double delta = 0;      // v - belief . corner (< 0)
  mutable int uses = 1;  // times it gave the bound since the last prune
};

class SawtoothBound {
 public:
  // The corners' values; factored_dims >= 0: the group's beliefs are products over that many
  // bits (states {0,1}^N, y static), and the scan reads their marginals (N operations a point
  // instead of 2^N); -1: the general sawtooth.
  void Init(std::vector<double> corner, int factored_dims) {
    corner_ = std::move(corner);
    factored_ = factored_dims >= 0;
    dims_ = factored_ ? factored_dims : 0;
  }
  const std::vector<double>& corner() const { return corner_; }
  bool factored() const { return factored_; }
  std::size_t num_points() const { return points_.size(); }

  // min(start, min over points of phi * delta) (<= 0), phi = min_y b(y) / c(y) <= mass. For
  // product beliefs phi = mass * prod_i min over the bit values of p_i(v) / c_i(v), from the
  // marginals of b (factored() only). Points are sorted by delta (most negative first): once
  // mass * delta >= best no later point can do better. Counts a use of the point that gave it.
  double Excess(const double* b, const double* marginals, double mass, double start) const {
    return factored_ ? ProductExcess(marginals, mass, start) : GeneralExcess(b, mass, start);
  }
  // Where a backup's upper value at b is below the bound: a corner improves (b a corner; every
  // point is re-expressed against the new corners) or b joins the points.
  void Improve(const std::vector<double>& b, double upper);
  // Drops the points that no evaluation used since the last prune, once they doubled (at least
  // 64): the bound may rise there, but a reported bound never does.
  void PruneUnused();

 private:
  double ProductExcess(const double* marginals, double mass, double start) const {
    std::size_t best_point = points_.size();
    const double best =
        SawtoothColumns(columns_, dims_, points_.size(), marginals, mass, start, &best_point);
    if (best_point < points_.size()) ++points_[best_point].uses;
    return best;
  }
  double GeneralExcess(const double* b, double mass, double start) const {
    const int n = static_cast<int>(corner_.size());
    double best = start;
    const UpperPoint* best_point = nullptr;
    for (const UpperPoint& pt : points_) {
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
  void SortPoints();
  // columns_ from points_ (factored groups).
  void IndexPoints();
  // Point pt into columns_ at position k.
  void InsertColumns(std::size_t k, const UpperPoint& pt);

  std::vector<double> corner_;
  std::vector<UpperPoint> points_;  // increasing delta
  // Factored groups: the points' deltas (column 0) and per bit i 1 / c_i and 1 / (1 - c_i) of
  // their marginals c (columns 1 + 2i, 2 + 2i), in the order of points_: SawtoothColumns()
  // takes several points at a time.
  std::vector<std::vector<double>> columns_;
  int points_after_prune_ = 0;
  bool factored_ = false;
  int dims_ = 0;
  std::vector<double> marginals_;  // InsertColumns()'s scratch
};

}  // namespace onral::plan::solver_internal
