// A group's lower bound: alpha vectors over the group's states, kept free of pointwise
// dominated ones, and the scans that find the best of them at a belief.
#pragma once

#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

#include "plan/solver/kernels.h"

namespace onral::plan::solver_internal {

class VectorStore {
 public:
  void set_size(int n) { n_ = n; }
  int size() const { return n_; }  // entries a vector: the group's states
  int count() const { return static_cast<int>(action_.size()); }
  const double* vec(int k) const { return values_.data() + static_cast<std::size_t>(k) * n_; }
  int action(int k) const { return action_[k]; }  // the model action of the vector's plan
  // Increasing: the order the vectors were added in (the scan cache's marks).
  const std::vector<long>& serials() const { return serial_; }
  long next_serial() const { return next_serial_; }
  // The index of the first vector of serial `serial` or later.
  int FirstFrom(long serial) const {
    return static_cast<int>(std::lower_bound(serial_.begin(), serial_.end(), serial) -
                            serial_.begin());
  }
  const std::vector<double>& values() const { return values_; }  // all entries, vector by vector
  std::size_t num_entries() const { return values_.size(); }

  // Appends v (size() values) with the next serial.
  void Append(const double* v, int action) {
    values_.insert(values_.end(), v, v + n_);
    action_.push_back(action);
    serial_.push_back(next_serial_++);
    sum_.push_back(SumInOrder(v, n_));
    max_.push_back(Largest(v, n_));
  }
  // Keeps the vectors k for which keep(k) holds, in their order: the scan cache relies on the
  // order of the serials. keep(k) is asked before vector k moves.
  template <typename KeepIf>
  void Keep(KeepIf keep) {
    int kept = 0;
    for (int k = 0; k < count(); ++k) {
      if (!keep(k)) continue;
      if (kept != k) {
        std::copy(vec(k), vec(k) + n_, values_.begin() + static_cast<std::ptrdiff_t>(kept) * n_);
        action_[kept] = action_[k];
        serial_[kept] = serial_[k];
        sum_[kept] = sum_[k];
        max_[kept] = max_[k];
      }
      ++kept;
    }
    values_.resize(static_cast<std::size_t>(kept) * n_);
    action_.resize(kept);
    serial_.resize(kept);
    sum_.resize(kept);
    max_.resize(kept);
  }
  // Adds v unless a vector dominates it pointwise, and drops those it dominates.
  // better_somewhere: v is known to beat every vector at some belief (so none dominates it);
  // that check is skipped.
  void Add(const std::vector<double>& v, int action, bool better_somewhere = false);

  // The best vector at b (the first of equals) and its value. Four vectors at a time, each sum
  // over the states in order (the bits of Dot()): four independent sums instead of one chain.
  double Best(const double* b, int* best) const { return BestFrom(b, 0, best); }
  // Best() among the vectors from index `first` on (-infinity when there are none).
  double BestFrom(const double* b, int first, int* best) const {
    double best_value = -std::numeric_limits<double>::infinity();
    const int n = n_, m = count();
    *best = first;
    int k = first;
    for (; k + 4 <= m; k += 4) {
      const double* a = vec(k);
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
      const double v = Dot(vec(k), b, n);
      if (v > best_value) {
        best_value = v;
        *best = k;
      }
    }
    return best_value;
  }
  // BestFrom(b[j], from) at `count` beliefs b[0..count), bit for bit, in batches of up to 16
  // (`scratch` holds a batch). Reads only: threads can share a store.
  void BestAt(const double* const* b, int count, int* best, double* value,
              std::vector<double>* scratch, int from = 0) const;

 private:
  int n_ = 0;
  std::vector<double> values_;  // count() vectors of n_ values, contiguous
  std::vector<int> action_;
  std::vector<long> serial_;
  std::vector<double> sum_, max_;  // each vector's entries summed in order, and its largest
  long next_serial_ = 0;
  std::vector<char> dominated_;  // Add()'s scratch
};

}  // namespace onral::plan::solver_internal
