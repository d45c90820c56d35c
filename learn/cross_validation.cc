#include "learn/cross_validation.h"

#include <algorithm>
#include <atomic>
#include <map>

#include "common/check.h"
#include "common/parallel.h"

namespace onral::learn {
namespace {

constexpr std::int8_t kNoPrediction = -1;

// Labeled instances of (behavior, attribute) and their object folds.
struct FoldPlan {
  std::vector<std::size_t> instances;  // labeled instances
  std::vector<int> fold;               // fold of each of them
  int num_folds = 0;
  int num_objects = 0;
};

// Folds are shared by every attribute and behavior: one seeded deal of all objects, so the
// training rows of a fold are the same for every attribute and share one kernel matrix.
FoldPlan PlanFolds(const BehaviorData& data, std::size_t a,
                   const std::map<std::string, int>& fold_of) {
  FoldPlan plan;
  std::map<std::string, bool> object_label;
  for (std::size_t i = 0; i < data.num_instances(); ++i) {
    if (data.labels[a][i] < 0) continue;
    object_label.emplace(data.object[i], data.labels[a][i] == 1);
  }
  plan.num_objects = static_cast<int>(object_label.size());
  if (object_label.size() < 2) return plan;
  plan.num_folds = CountFolds(fold_of);
  for (std::size_t i = 0; i < data.num_instances(); ++i) {
    if (data.labels[a][i] < 0) continue;
    plan.instances.push_back(i);
    plan.fold.push_back(fold_of.at(data.object[i]));
  }
  return plan;
}

// Predictions of one context for one attribute: from the model without the instance's own
// fold (single) and, for nested weights, from the models without each pair of folds.
struct ContextPredictions {
  std::vector<std::int8_t> single;             // per planned instance
  std::vector<std::vector<std::int8_t>> pair;  // [excluded fold k][planned instance], for
                                               // instances outside fold k, model w/o {k, own}
};

// One exclusion set of folds (one fold: the outer CV; two folds: the nested weights) for one
// context: the rows of the other folds fix one kernel; every attribute trains on its labeled
// subset of them and predicts its labeled rows of the excluded folds.
void PredictExclusion(const BehaviorData& data, std::size_t m,
                      const std::vector<int>& instance_fold,
                      const std::vector<int>& attribute_indices, const std::vector<FoldPlan>& plans,
                      const SvmOptions& svm, int k, int j, std::vector<ContextPredictions>* out) {
  auto excluded = [&](int fold) { return fold == k || fold == j; };
  const std::size_t width = data.widths[m];
  std::vector<std::size_t> train_instances, query_instances;
  std::vector<double> train_rows, query_rows;
  for (std::size_t i = 0; i < data.num_instances(); ++i) {
    if (!data.present[m][i] || instance_fold[i] < 0) continue;
    auto row = data.row(m, i);
    if (excluded(instance_fold[i])) {
      query_instances.push_back(i);
      query_rows.insert(query_rows.end(), row.begin(), row.end());
    } else {
      train_instances.push_back(i);
      train_rows.insert(train_rows.end(), row.begin(), row.end());
    }
  }
  if (train_instances.empty() || query_instances.empty()) return;
  SharedKernel kernel(train_rows, width, svm);
  kernel.SetQueries(query_rows);
  std::vector<int> query_index(data.num_instances(), -1);
  for (std::size_t q = 0; q < query_instances.size(); ++q)
    query_index[query_instances[q]] = static_cast<int>(q);
  for (std::size_t s = 0; s < attribute_indices.size(); ++s) {
    const FoldPlan& plan = plans[s];
    if (plan.num_folds < 2) continue;
    const std::size_t a = attribute_indices[s];
    std::vector<std::size_t> train;
    std::vector<bool> labels;
    for (std::size_t t = 0; t < train_instances.size(); ++t) {
      const auto label = data.labels[a][train_instances[t]];
      if (label < 0) continue;
      train.push_back(t);
      labels.push_back(label == 1);
    }
    if (train.empty()) continue;
    const std::vector<double> decisions = kernel.TrainAndDecide(train, labels);
    ContextPredictions& p = (*out)[s];
    for (std::size_t q = 0; q < plan.instances.size(); ++q) {
      const int index = query_index[plan.instances[q]];
      if (index < 0) continue;
      const std::int8_t prediction = decisions[index] > 0 ? 1 : 0;
      const int fold = plan.fold[q];
      if (j < 0) {
        p.single[q] = prediction;
      } else {
        // Model without {k, j}: fold j's rows score context m for test fold k, and vice versa.
        if (fold == j) p.pair[k][q] = prediction;
        if (fold == k) p.pair[j][q] = prediction;
      }
    }
  }
}

Confusion Count(const BehaviorData& data, std::size_t a, const FoldPlan& plan,
                const std::vector<std::int8_t>& predictions, int skip_fold = -1) {
  Confusion confusion;
  for (std::size_t q = 0; q < plan.instances.size(); ++q) {
    if (predictions[q] == kNoPrediction || plan.fold[q] == skip_fold) continue;
    confusion.Add(data.labels[a][plan.instances[q]] == 1, predictions[q] == 1);
  }
  return confusion;
}

// Kappa-weighted vote of the contexts on each planned instance.
std::vector<std::int8_t> FusedPredictions(const BehaviorData& data, std::size_t a,
                                          const FoldPlan& plan,
                                          const std::vector<ContextPredictions>& contexts,
                                          const std::vector<Confusion>& outer, bool nested) {
  const std::size_t n = plan.instances.size();
  const std::size_t num_modalities = contexts.size();
  std::vector<std::int8_t> fused(n, kNoPrediction);
  for (int k = 0; k < plan.num_folds; ++k) {
    std::vector<double> weight(num_modalities, 0.0);
    for (std::size_t m = 0; m < num_modalities; ++m) {
      const double kappa = (nested && num_modalities > 1)
                               ? Count(data, a, plan, contexts[m].pair[k], k).Kappa()
                               : outer[m].Kappa();
      weight[m] = std::max(0.0, kappa);
    }
    // Majority class of the training folds breaks ties.
    int positives = 0, total = 0;
    for (std::size_t q = 0; q < n; ++q) {
      if (plan.fold[q] == k) continue;
      ++total;
      positives += data.labels[a][plan.instances[q]] == 1;
    }
    const bool majority = 2 * positives > total;
    for (std::size_t q = 0; q < n; ++q) {
      if (plan.fold[q] != k) continue;
      double vote = 0, weight_sum = 0;
      int voters = 0, yes = 0;
      for (std::size_t m = 0; m < num_modalities; ++m) {
        const std::int8_t p = contexts[m].single[q];
        if (p == kNoPrediction) continue;
        ++voters;
        yes += p;
        vote += weight[m] * (p == 1 ? 1.0 : -1.0);
        weight_sum += weight[m];
      }
      if (voters == 0) continue;
      if (weight_sum == 0) vote = 2.0 * yes - voters;  // no context better than chance: plain vote
      fused[q] = vote > 0 ? 1 : (vote < 0 ? 0 : (majority ? 1 : 0));
    }
  }
  return fused;
}

}  // namespace

CrossValidationResult CrossValidate(const Dataset& dataset,
                                    const std::vector<int>& attribute_indices,
                                    const LearnOptions& options, const ProgressCallback& progress) {
  return CrossValidateWithFolds(dataset, attribute_indices,
                                SharedFolds(dataset, attribute_indices, options.folds), options,
                                progress);
}

std::map<std::string, int> SharedFolds(const Dataset& dataset,
                                       const std::vector<int>& attribute_indices,
                                       const FoldOptions& options) {
  // One deal of every object that has a label for any requested attribute.
  std::map<std::string, bool> objects;
  for (const auto& data : dataset.behaviors) {
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      for (int a : attribute_indices) {
        if (data.labels[a][i] >= 0) {
          objects.emplace(data.object[i], false);
          break;
        }
      }
    }
  }
  return objects.size() >= 2 ? AssignObjectFolds(objects, options) : std::map<std::string, int>{};
}

CrossValidationResult CrossValidateWithFolds(const Dataset& dataset,
                                             const std::vector<int>& attribute_indices,
                                             const std::map<std::string, int>& fold_of,
                                             const LearnOptions& options,
                                             const ProgressCallback& progress) {
  options.svm.Validate();
  const std::size_t num_attributes = attribute_indices.size();
  for (int a : attribute_indices) {
    ONRAL_CHECK(a >= 0 && a < static_cast<int>(dataset.attributes.size()));
  }
  const int num_folds = CountFolds(fold_of);

  std::vector<std::vector<FoldPlan>> plans(dataset.behaviors.size());
  std::vector<std::vector<int>> instance_fold(dataset.behaviors.size());
  struct Job {
    std::size_t b, m;
    int k, j;  // excluded folds (j = -1: one fold)
  };
  std::vector<Job> jobs;
  // predictions[b][m][s]
  std::vector<std::vector<std::vector<ContextPredictions>>> predictions(dataset.behaviors.size());
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    for (std::size_t s = 0; s < num_attributes; ++s)
      plans[b].push_back(PlanFolds(data, attribute_indices[s], fold_of));
    instance_fold[b].assign(data.num_instances(), -1);
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      auto it = fold_of.find(data.object[i]);
      if (it != fold_of.end()) instance_fold[b][i] = it->second;
    }
    const bool nested = options.nested_fusion_weights && data.modalities.size() > 1;
    predictions[b].resize(data.modalities.size());
    for (std::size_t m = 0; m < data.modalities.size(); ++m) {
      for (std::size_t s = 0; s < num_attributes; ++s) {
        ContextPredictions p;
        const std::size_t n = plans[b][s].instances.size();
        p.single.assign(n, kNoPrediction);
        if (nested)
          p.pair.assign(std::max(num_folds, 0), std::vector<std::int8_t>(n, kNoPrediction));
        predictions[b][m].push_back(std::move(p));
      }
      if (num_folds < 2) continue;
      for (int k = 0; k < num_folds; ++k) {
        jobs.push_back({b, m, k, -1});
        if (!nested) continue;
        for (int j = k + 1; j < num_folds; ++j) jobs.push_back({b, m, k, j});
      }
    }
  }
  std::atomic<std::size_t> done{0};
  RunParallel(jobs.size(), options.num_threads, [&](std::size_t index) {
    const Job& job = jobs[index];
    PredictExclusion(dataset.behaviors[job.b], job.m, instance_fold[job.b], attribute_indices,
                     plans[job.b], options.svm, job.k, job.j, &predictions[job.b][job.m]);
    const std::size_t finished = ++done;
    if (progress) progress(finished, jobs.size());
  });

  CrossValidationResult result;
  std::vector<std::vector<std::vector<ContextPredictions*>>> by_ba(dataset.behaviors.size());
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    by_ba[b].assign(num_attributes, {});
    for (std::size_t m = 0; m < data.modalities.size(); ++m) {
      for (std::size_t s = 0; s < num_attributes; ++s) {
        const std::size_t a = attribute_indices[s];
        const FoldPlan& plan = plans[b][s];
        Score score;
        score.behavior = data.behavior;
        score.context = data.context(m);
        score.attribute = dataset.attributes[a];
        score.confusion = Count(data, a, plan, predictions[b][m][s].single);
        score.kappa = score.confusion.Kappa();
        score.n = static_cast<int>(score.confusion.Total());
        score.num_objects = plan.num_objects;
        result.contexts.push_back(score);
        by_ba[b][s].push_back(&predictions[b][m][s]);
      }
    }
  }
  std::size_t first_context = 0;
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    for (std::size_t s = 0; s < num_attributes; ++s) {
      const std::size_t a = attribute_indices[s];
      std::vector<ContextPredictions> contexts;
      std::vector<Confusion> outer;
      for (std::size_t m = 0; m < data.modalities.size(); ++m) {
        contexts.push_back(*by_ba[b][s][m]);
        outer.push_back(result.contexts[first_context + m * num_attributes + s].confusion);
      }
      const bool nested = options.nested_fusion_weights && data.modalities.size() > 1;
      const auto fused = FusedPredictions(data, a, plans[b][s], contexts, outer, nested);
      Score score;
      score.behavior = data.behavior;
      score.attribute = dataset.attributes[a];
      score.confusion = Count(data, a, plans[b][s], fused);
      score.kappa = score.confusion.Kappa();
      score.n = static_cast<int>(score.confusion.Total());
      score.num_objects = plans[b][s].num_objects;
      result.behaviors.push_back(score);
    }
    first_context += data.modalities.size() * num_attributes;
  }
  return result;
}

}  // namespace onral::learn
