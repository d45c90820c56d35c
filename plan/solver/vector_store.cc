#include "plan/solver/vector_store.h"

namespace onral::plan::solver_internal {

void VectorStore::Add(const std::vector<double>& v, int action, bool better_somewhere) {
  const int n = n_;
  for (int k = 0; k < count() && !better_somewhere; ++k) {
    const double* w = vec(k);
    bool dominates_new = true;
    for (int i = 0; i < n && dominates_new; ++i) dominates_new = w[i] >= v[i];
    if (dominates_new) return;
  }
  dominated_.resize(count());
  if (Dominated(v.data(), SumInOrder(v.data(), n), Largest(v.data(), n), values_.data(),
                sum_.data(), max_.data(), count(), n, dominated_.data()) > 0) {
    Keep([&](int k) { return !dominated_[k]; });
  }
  Append(v.data(), action);
}

void VectorStore::BestAt(const double* const* b, int count, int* best, double* value,
                         std::vector<double>* scratch, int from) const {
  const int n = n_;
  for (int first = 0; first < count;) {
    const int left = count - first;
    if (left == 1) {
      value[first] = BestFrom(b[first], from, best + first);
      break;
    }
    const int width = left > 8 ? 16 : left > 4 ? 8 : 4;
    const int take = std::min(left, width);
    scratch->assign(static_cast<std::size_t>(n) * width, 0.0);
    for (int j = 0; j < take; ++j) {
      for (int i = 0; i < n; ++i)
        (*scratch)[static_cast<std::size_t>(i) * width + j] = b[first + j][i];
    }
    const double* t = scratch->data();
    const int m = this->count() - from;
    const double* alpha = vec(from);
    if (width == 16) ScanColumns<16>(alpha, m, n, t, take, best + first, value + first);
    if (width == 8) ScanColumns<8>(alpha, m, n, t, take, best + first, value + first);
    if (width == 4) ScanColumns<4>(alpha, m, n, t, take, best + first, value + first);
    for (int j = first; j < first + take; ++j) best[j] += from;
    first += take;
  }
}

}  // namespace onral::plan::solver_internal
