#include "learn/cross_validation.h"

#include <algorithm>
#include <atomic>
#include <map>
#include <thread>

#include "common/check.h"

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

FoldPlan PlanFolds(const BehaviorData& data, std::size_t a, const FoldOptions& options) {
  FoldPlan plan;
  std::map<std::string, bool> object_label;
  for (std::size_t i = 0; i < data.num_instances(); ++i) {
    if (data.labels[a][i] < 0) continue;
    object_label.emplace(data.object[i], data.labels[a][i] == 1);
  }
  plan.num_objects = static_cast<int>(object_label.size());
  if (object_label.size() < 2) return plan;
  const auto fold_of = AssignObjectFolds(object_label, options);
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
  std::vector<std::int8_t> single;              // per planned instance
  std::vector<std::vector<std::int8_t>> pair;   // [excluded fold k][planned instance], for
                                                // instances outside fold k, model w/o {k, own}
};

// Trains on the planned instances (present in modality m) whose fold is not excluded, and
// predicts those for which `predict` holds.
template <typename Excluded, typename Predict>
void TrainAndPredict(const BehaviorData& data, std::size_t m, std::size_t a, const FoldPlan& plan,
                     const SvmOptions& svm, Excluded excluded, Predict predict,
                     std::vector<std::int8_t>* out) {
  const std::size_t width = data.widths[m];
  std::vector<double> rows;
  std::vector<bool> labels;
  for (std::size_t k = 0; k < plan.instances.size(); ++k) {
    const std::size_t i = plan.instances[k];
    if (!data.present[m][i] || excluded(plan.fold[k])) continue;
    auto row = data.row(m, i);
    rows.insert(rows.end(), row.begin(), row.end());
    labels.push_back(data.labels[a][i] == 1);
  }
  if (labels.empty()) return;  // nothing to learn from: no predictions
  const SvmClassifier classifier = SvmClassifier::Train(rows, width, labels, svm);
  for (std::size_t k = 0; k < plan.instances.size(); ++k) {
    const std::size_t i = plan.instances[k];
    if (!data.present[m][i] || !predict(plan.fold[k])) continue;
    (*out)[k] = classifier.Predict(data.row(m, i)) ? 1 : 0;
  }
}

ContextPredictions PredictContext(const BehaviorData& data, std::size_t m, std::size_t a,
                                  const FoldPlan& plan, const LearnOptions& options, bool nested) {
  ContextPredictions p;
  const std::size_t n = plan.instances.size();
  p.single.assign(n, kNoPrediction);
  for (int k = 0; k < plan.num_folds; ++k) {
    TrainAndPredict(data, m, a, plan, options.svm, [k](int f) { return f == k; },
                    [k](int f) { return f == k; }, &p.single);
  }
  if (!nested) return p;
  p.pair.assign(plan.num_folds, std::vector<std::int8_t>(n, kNoPrediction));
  for (int k = 0; k < plan.num_folds; ++k) {
    for (int j = k + 1; j < plan.num_folds; ++j) {
      // One model without folds {k, j} serves both: fold j's weight check when k is tested,
      // and fold k's when j is tested.
      std::vector<std::int8_t> both(n, kNoPrediction);
      TrainAndPredict(data, m, a, plan, options.svm, [k, j](int f) { return f == k || f == j; },
                      [k, j](int f) { return f == k || f == j; }, &both);
      for (std::size_t q = 0; q < n; ++q) {
        if (plan.fold[q] == j) p.pair[k][q] = both[q];
        if (plan.fold[q] == k) p.pair[j][q] = both[q];
      }
    }
  }
  return p;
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

template <typename Job>
void RunParallel(std::size_t count, int num_threads, Job job) {
  int threads = num_threads > 0 ? num_threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, std::min<int>(threads, static_cast<int>(count)));
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < count; i = next++) job(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& thread : pool) thread.join();
}

}  // namespace

CrossValidationResult CrossValidate(const Dataset& dataset, const std::vector<int>& attribute_indices,
                                    const LearnOptions& options, const ProgressCallback& progress) {
  options.svm.Validate();
  struct Job {
    std::size_t b, m, a_slot;
  };
  const std::size_t num_attributes = attribute_indices.size();
  // Plans per (behavior, attribute slot).
  std::vector<std::vector<FoldPlan>> plans(dataset.behaviors.size());
  std::vector<Job> jobs;
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    for (std::size_t s = 0; s < num_attributes; ++s) {
      ONRAL_CHECK(attribute_indices[s] >= 0 &&
                  attribute_indices[s] < static_cast<int>(dataset.attributes.size()));
      plans[b].push_back(PlanFolds(data, attribute_indices[s], options.folds));
    }
    for (std::size_t m = 0; m < data.modalities.size(); ++m)
      for (std::size_t s = 0; s < num_attributes; ++s) jobs.push_back({b, m, s});
  }
  std::vector<ContextPredictions> predictions(jobs.size());
  std::atomic<std::size_t> done{0};
  RunParallel(jobs.size(), options.num_threads, [&](std::size_t j) {
    const Job& job = jobs[j];
    const auto& data = dataset.behaviors[job.b];
    const bool nested = options.nested_fusion_weights && data.modalities.size() > 1;
    predictions[j] = PredictContext(data, job.m, attribute_indices[job.a_slot],
                                    plans[job.b][job.a_slot], options, nested);
    const std::size_t finished = ++done;
    if (progress) progress(finished, jobs.size());
  });

  CrossValidationResult result;
  std::size_t j = 0;
  std::vector<std::vector<std::vector<ContextPredictions*>>> by_ba(dataset.behaviors.size());
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    const auto& data = dataset.behaviors[b];
    by_ba[b].assign(num_attributes, {});
    for (std::size_t m = 0; m < data.modalities.size(); ++m) {
      for (std::size_t s = 0; s < num_attributes; ++s, ++j) {
        const std::size_t a = attribute_indices[s];
        const FoldPlan& plan = plans[b][s];
        Score score;
        score.behavior = data.behavior;
        score.context = data.context(m);
        score.attribute = dataset.attributes[a];
        score.confusion = Count(data, a, plan, predictions[j].single);
        score.kappa = score.confusion.Kappa();
        score.n = static_cast<int>(score.confusion.Total());
        score.num_objects = plan.num_objects;
        result.contexts.push_back(score);
        by_ba[b][s].push_back(&predictions[j]);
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
