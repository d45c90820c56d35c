// The relaxations' grid bounds: tensor terms and grid-to-grid interpolation (grid_bounds.h).
#include "plan/solver/grid_bounds.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace onral::plan::solver_internal {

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

}  // namespace onral::plan::solver_internal
