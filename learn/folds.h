#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace onral::learn {

/// Object-grouped, stratified k-fold assignment: every trial of an object falls in the fold of
/// its object, and positive and negative objects are dealt evenly across folds.
struct FoldOptions {
  int num_folds = 5;  // clipped to the number of objects; >= objects gives leave-one-out
  std::uint64_t seed = 1;
};

/// object -> fold in [0, num_folds). `labels` maps each labeled object to its value; the
/// assignment depends only on the object names, their labels and the seed (not map order
/// or thread count). @throws std::invalid_argument if options.num_folds < 2.
std::map<std::string, int> AssignObjectFolds(const std::map<std::string, bool>& labels,
                                             const FoldOptions& options);

/// Number of distinct folds an assignment uses.
int CountFolds(const std::map<std::string, int>& folds);

}  // namespace onral::learn
