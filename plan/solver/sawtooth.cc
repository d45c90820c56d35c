#include "plan/solver/sawtooth.h"

#include <utility>

namespace onral::plan::solver_internal {

void SawtoothBound::Improve(const std::vector<double>& b, double upper) {
  const int n = static_cast<int>(corner_.size());
  int support = 0, at = -1;
  for (int i = 0; i < n; ++i) {
    if (b[i] > 0) {
      ++support;
      at = i;
    }
  }
  if (support == 1) {
    std::vector<double> values;
    for (const auto& pt : points_)
      values.push_back(pt.delta + Dot(corner_.data(), pt.belief.data(), n));
    corner_[at] = std::min(corner_[at], upper);
    std::vector<UpperPoint> kept;
    for (std::size_t k = 0; k < points_.size(); ++k) {
      points_[k].delta = values[k] - Dot(corner_.data(), points_[k].belief.data(), n);
      if (points_[k].delta < 0) kept.push_back(std::move(points_[k]));
    }
    points_ = std::move(kept);
    SortPoints();
    return;
  }
  UpperPoint pt;
  pt.belief = b;
  pt.delta = upper - Dot(corner_.data(), b.data(), n);
  if (pt.delta < 0) {
    auto where = std::upper_bound(points_.begin(), points_.end(), pt.delta,
                                  [](double d, const UpperPoint& q) { return d < q.delta; });
    if (factored_) InsertColumns(static_cast<std::size_t>(where - points_.begin()), pt);
    points_.insert(where, std::move(pt));
  }
}

void SawtoothBound::PruneUnused() {
  if (static_cast<int>(points_.size()) < std::max(64, 2 * points_after_prune_)) return;
  std::vector<UpperPoint> kept;
  for (auto& pt : points_) {
    if (pt.uses == 0) continue;
    pt.uses = 0;
    kept.push_back(std::move(pt));
  }
  points_ = std::move(kept);
  IndexPoints();
  points_after_prune_ = static_cast<int>(points_.size());
}

void SawtoothBound::SortPoints() {
  std::stable_sort(points_.begin(), points_.end(),
                   [](const UpperPoint& a, const UpperPoint& b) { return a.delta < b.delta; });
  IndexPoints();
}

void SawtoothBound::IndexPoints() {
  columns_.clear();
  if (!factored_) return;
  for (std::size_t k = 0; k < points_.size(); ++k) InsertColumns(k, points_[k]);
}

// Its delta and the inverses of its marginals (a huge number for 0, which only makes phi
// smaller: still valid).
void SawtoothBound::InsertColumns(std::size_t k, const UpperPoint& pt) {
  const auto at = static_cast<std::ptrdiff_t>(k);
  marginals_.resize(dims_);
  ProductMarginals(pt.belief.data(), static_cast<int>(pt.belief.size()), dims_, marginals_.data());
  if (columns_.empty()) columns_.assign(1 + 2 * dims_, {});
  columns_[0].insert(columns_[0].begin() + at, pt.delta);
  for (int i = 0; i < dims_; ++i) {
    const double c = marginals_[i];
    columns_[1 + 2 * i].insert(columns_[1 + 2 * i].begin() + at, c > 0 ? 1 / c : 1e300);
    columns_[2 + 2 * i].insert(columns_[2 + 2 * i].begin() + at, c < 1 ? 1 / (1 - c) : 1e300);
  }
}

}  // namespace onral::plan::solver_internal
