#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "learn/confusion.h"
#include "learn/dataset.h"
#include "learn/folds.h"
#include "learn/svm_classifier.h"

namespace onral::learn {

/// Options of CrossValidate() and TrainModels(). Defaults: see docs/learn.md.
struct LearnOptions {
  SvmOptions svm;
  FoldOptions folds;    // object-grouped, stratified; seed fixes the split
  int num_threads = 0;  // 0: all cores; results are identical for any count
  /// Fusion weights of a fold from the training folds only (nested: each training fold is
  /// scored by a model trained without it and without the test fold). Off: weights from
  /// the context's outer-CV kappa, cheaper, but the test fold's labels leak into its weights.
  bool nested_fusion_weights = true;
};

/// Cross-validated score of one context (or one behavior's fused classifier) on one attribute.
struct Score {
  std::string behavior;
  std::string context;  // "<behavior>_<modality>"; empty for a behavior-level score
  std::string attribute;
  Confusion confusion;  // raw counts over the labeled instances
  double kappa = 0;
  int n = 0;            // labeled instances scored
  int num_objects = 0;  // labeled objects
};

struct CrossValidationResult {
  std::vector<Score> contexts;   // per (behavior, modality, attribute), in dataset order
  std::vector<Score> behaviors;  // per (behavior, attribute): the kappa-weighted vote
};

/// Called after each finished (context, attribute) job with (done, total); from any thread.
using ProgressCallback = std::function<void(std::size_t done, std::size_t total)>;

/// Object-grouped k-fold cross-validation of every context and of every behavior-level
/// kappa-weighted vote, for the attributes `attribute_indices` of `dataset`. A fold with one
/// class trains a constant classifier; fewer than two labeled objects give empty counts.
CrossValidationResult CrossValidate(const Dataset& dataset,
                                    const std::vector<int>& attribute_indices,
                                    const LearnOptions& options,
                                    const ProgressCallback& progress = {});

/// The fold assignment CrossValidate() deals: every object labeled for any of
/// `attribute_indices`, in one seeded deal (empty with fewer than two objects).
std::map<std::string, int> SharedFolds(const Dataset& dataset,
                                       const std::vector<int>& attribute_indices,
                                       const FoldOptions& options);

/// CrossValidate() with a given fold assignment (object -> fold; it must hold every labeled
/// object of `dataset`), so a run over some behaviors deals exactly as a run over all of them.
CrossValidationResult CrossValidateWithFolds(const Dataset& dataset,
                                             const std::vector<int>& attribute_indices,
                                             const std::map<std::string, int>& fold_of,
                                             const LearnOptions& options,
                                             const ProgressCallback& progress = {});

}  // namespace onral::learn
