#include "learn/folds.h"

#include <algorithm>
#include <random>
#include <set>
#include <stdexcept>

namespace onral::learn {

std::map<std::string, int> AssignObjectFolds(const std::map<std::string, bool>& labels,
                                             const FoldOptions& options) {
  if (options.num_folds < 2) {
    throw std::invalid_argument("FoldOptions::num_folds = " + std::to_string(options.num_folds) +
                                ". Violated constraint: >= 2");
  }
  std::vector<std::string> positives, negatives;
  for (const auto& [object, value] : labels) (value ? positives : negatives).push_back(object);
  const int folds = std::min<int>(options.num_folds, static_cast<int>(labels.size()));
  std::mt19937_64 rng(options.seed);
  std::shuffle(positives.begin(), positives.end(), rng);
  std::shuffle(negatives.begin(), negatives.end(), rng);
  std::map<std::string, int> fold_of;
  // Deal positives, then continue dealing negatives where the positives stopped, so fold
  // sizes differ by at most one and each class is spread evenly.
  int next = 0;
  for (const auto& object : positives) fold_of[object] = next++ % std::max(folds, 1);
  for (const auto& object : negatives) fold_of[object] = next++ % std::max(folds, 1);
  return fold_of;
}

int CountFolds(const std::map<std::string, int>& folds) {
  std::set<int> distinct;
  for (const auto& [object, fold] : folds) distinct.insert(fold);
  return static_cast<int>(distinct.size());
}

}  // namespace onral::learn
