#include "plan/experiment/loop.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>

#include "common/check.h"
#include "common/parallel.h"
#include "learn/artefacts.h"
#include "learn/models.h"
#include "plan/alpha_vectors.h"
#include "plan/belief.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/onral_model.h"

namespace onral::plan {
namespace {

using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Random streams (DeriveSeed's `stream`).
constexpr std::uint64_t kSplitStream = 1, kPretrainStream = 2, kTrainStream = 3, kTestStream = 4,
                        kValidationStream = 5;

bool IsRandom(Strategy s) {
  return s == Strategy::kRandomLegal || s == Strategy::kRandomLegalOffline;
}
bool IsShaped(Strategy s) { return s == Strategy::kItrs || s == Strategy::kItrsCalibrated; }

// Runs fn(i) for i in [0, n) on up to `threads` threads (at least one); rethrows the
// exception of the lowest-numbered failed call.
void ParallelFor(int n, int threads, const std::function<void(int)>& fn) {
  RunParallel(static_cast<std::size_t>(std::max(n, 0)), std::max(threads, 1),
              [&](std::size_t i) { fn(static_cast<int>(i)); });
}

std::string Bits(int y, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += ((y >> i) & 1) ? '1' : '0';
  return s;
}

// The policy of one query under the current models.
struct QueryPolicy {
  std::unique_ptr<Pomdp> pomdp;
  AlphaVectors policy;  // empty for Random Legal
};

std::vector<std::size_t> InstanceCounts(const learn::Dataset& dataset) {
  std::vector<std::size_t> counts;
  for (const auto& data : dataset.behaviors) counts.push_back(data.num_instances());
  return counts;
}

// What a trial collected: behavior (recorded index) and the recorded instance drawn.
struct Collected {
  std::size_t behavior = 0;
  std::size_t instance = 0;
};

struct TrialDraw {
  std::string object;
  std::vector<int> query;  // attribute slots, ascending
};

// A training trial and its feedback, as FitReliability() reads it.
struct LabeledTrial {
  std::vector<int> query;                         // attribute slots
  std::vector<std::pair<int, int>> observations;  // (POMDP behavior, z bits) of each success
  int answer = 0;
  bool correct = false;
};

class Loop {
 public:
  Loop(const learn::Dataset& recorded, const std::vector<std::string>& attributes,
       const LoopOptions& options)
      : recorded_(recorded),
        attributes_(attributes),
        options_(options),
        library_(BuildTrialLibrary(recorded)),
        predictions_(attributes.size(), InstanceCounts(recorded)) {
    options_.Validate();
    n_ = options_.attributes_per_query;
    if (options_.trials_per_batch == 0) options_.trials_per_batch = n_ == 1 ? 40 : 50;
    if (options_.budget_seconds == 0) options_.budget_seconds = n_ == 1 ? 50 : 80;
    if (options_.max_trial_seconds == 0) options_.max_trial_seconds = 4 * options_.budget_seconds;
    options_.learn.folds.seed = DeriveSeed(options_.seed, 0, 0);
    options_.learn.num_threads = options_.num_threads;
    if (!IsShaped(options_.strategy)) options_.itrs.alpha = options_.itrs.beta = 0;
    if (options_.strategy == Strategy::kItrsCalibrated) options_.bounded_shaping = true;
    if (static_cast<int>(attributes_.size()) < n_) {
      throw std::invalid_argument("RunOnralLoop: fewer attributes than attributes_per_query");
    }
    for (const auto& a : attributes_) {
      const int index = recorded_.AttributeIndex(a);
      if (index < 0)
        throw std::invalid_argument("RunOnralLoop: attribute '" + a + "' is not in the dataset");
      recorded_attribute_.push_back(index);
    }
    // Behaviors: the recorded ones with a known role and a cost.
    for (std::size_t b = 0; b < recorded_.behaviors.size(); ++b) {
      const std::string& name = recorded_.behaviors[b].behavior;
      const std::string role = BehaviorRole(name);
      if (!IsKnownRole(role)) continue;
      if (!options_.costs.count(name) && !options_.costs.count(role)) {
        throw std::invalid_argument("RunOnralLoop: no cost for behavior '" + name + "'");
      }
      behaviors_.push_back(name);
      recorded_behavior_.push_back(b);
    }
    if (behaviors_.empty())
      throw std::invalid_argument("RunOnralLoop: no behavior with a known role");
    // The robot's dataset: the recorded structure, no instances yet.
    robot_.attributes = attributes_;
    for (const auto& data : recorded_.behaviors) {
      learn::BehaviorData empty;
      empty.behavior = data.behavior;
      empty.modalities = data.modalities;
      empty.widths = data.widths;
      empty.values.resize(data.modalities.size());
      empty.present.resize(data.modalities.size());
      empty.labels.resize(attributes_.size());
      robot_.behaviors.push_back(std::move(empty));
    }
    classifiers_.assign(attributes_.size(), {});
    owners_.assign(attributes_.size(), nullptr);
    scores_.assign(attributes_.size(), {});
  }

  LoopResult Run(const LoopCallback& callback) {
    LoopResult result;
    result.attributes = attributes_;
    result.behaviors = behaviors_;
    Split(&result);
    Pretrain(&result);
    std::set<int> changed;
    for (int a = 0; a < static_cast<int>(attributes_.size()); ++a) changed.insert(a);
    double training_seconds = 0;
    for (int batch = 0; batch <= options_.num_batches; ++batch) {
      CurvePoint point;
      point.batch = batch;
      if (batch > 0) {
        auto start = Clock::now();
        changed = TrainBatch(batch, &result, &training_seconds);
        point.trial_seconds += SecondsSince(start);
      }
      auto start = Clock::now();
      Retrain(changed);
      point.learn_seconds = SecondsSince(start);
      point.training_cost_hours = training_seconds / 3600;
      Evaluate(batch, &point, &result);
      if (callback) callback(point);
      result.curve.push_back(std::move(point));
    }
    result.final_instances = 0;
    for (const auto& data : robot_.behaviors) result.final_instances += data.num_instances();
    result.num_simulated_steps = steps_;
    if (options_.keep_dataset) result.dataset = robot_;
    return result;
  }

 private:
  void Split(LoopResult* result) {
    // Objects with at least N labeled attributes take part (ISPY32 labels only some attributes
    // of each object); their queries are drawn among their labeled attributes.
    for (const auto& [object, truth] : library_.truth) {
      int labeled = 0;
      for (int index : recorded_attribute_) labeled += truth[index] >= 0;
      if (labeled >= n_) objects_.push_back(object);
    }
    if (objects_.size() < 3) {
      throw std::invalid_argument("RunOnralLoop: fewer than 3 objects with " + std::to_string(n_) +
                                  " labeled attributes");
    }
    std::mt19937_64 rng(DeriveSeed(options_.seed, kSplitStream, 0));
    std::shuffle(objects_.begin(), objects_.end(), rng);
    const std::size_t third = objects_.size() / 3;
    result->pretraining_objects.assign(objects_.begin(), objects_.begin() + third);
    result->training_objects.assign(objects_.begin() + third, objects_.begin() + 2 * third);
    result->testing_objects.assign(objects_.begin() + 2 * third, objects_.end());
    for (auto* part :
         {&result->pretraining_objects, &result->training_objects, &result->testing_objects}) {
      std::sort(part->begin(), part->end());
    }
    if (options_.auto_delta) {
      // The most recordings of one behavior the robot could label: on pretraining and
      // training objects (the whole training third, also when part of it validates).
      const std::set<std::string> labelable(objects_.begin(), objects_.begin() + 2 * third);
      std::size_t most = 0;
      for (std::size_t b : recorded_behavior_) {
        std::size_t count = 0;
        for (const auto& object : recorded_.behaviors[b].object) count += labelable.count(object);
        most = std::max(most, count);
      }
      options_.itrs.delta = static_cast<double>(most + 1);
    }
    if (options_.evaluate_on_validation) {
      // A seeded third of the training objects (at least one) validates; the rest train.
      std::vector<std::string> training = result->training_objects;
      std::mt19937_64 pick(DeriveSeed(options_.seed, kValidationStream, 0));
      std::shuffle(training.begin(), training.end(), pick);
      const std::size_t validation = std::max<std::size_t>(1, training.size() / 3);
      if (training.size() < 2)
        throw std::invalid_argument("RunOnralLoop: too few training objects to validate on");
      result->testing_objects.assign(training.begin(), training.begin() + validation);
      result->training_objects.assign(training.begin() + validation, training.end());
      for (auto* part : {&result->training_objects, &result->testing_objects})
        std::sort(part->begin(), part->end());
    }
    training_objects_ = result->training_objects;
    testing_objects_ = result->testing_objects;
  }

  double Cost(std::size_t behavior) const {
    const std::string& name = behaviors_[behavior];
    auto it = options_.costs.find(name);
    if (it == options_.costs.end()) it = options_.costs.find(BehaviorRole(name));
    return it->second;
  }

  void AddCollected(const std::string& object, const Collected& c,
                    const std::vector<std::int8_t>& labels) {
    const auto& data = recorded_.behaviors[c.behavior];
    if (options_.merge_repeated_recordings) {
      const auto key = std::make_tuple(c.behavior, object, data.trial[c.instance]);
      const auto it = instance_of_.find(key);
      if (it != instance_of_.end()) {
        auto& robot = robot_.behaviors[c.behavior];
        for (std::size_t a = 0; a < labels.size(); ++a) {
          if (labels[a] >= 0) robot.labels[a][it->second] = labels[a];
        }
        return;
      }
      instance_of_[key] = robot_.behaviors[c.behavior].num_instances();
    }
    std::vector<std::span<const double>> rows(data.modalities.size());
    for (std::size_t m = 0; m < data.modalities.size(); ++m) {
      if (data.present[m][c.instance]) rows[m] = data.row(m, c.instance);
    }
    learn::AddInstance(&robot_.behaviors[c.behavior], object, data.trial[c.instance], rows, labels);
  }

  std::vector<std::int8_t> TruthLabels(const std::string& object) const {
    const auto& truth = library_.truth.at(object);
    std::vector<std::int8_t> labels;
    for (int index : recorded_attribute_) labels.push_back(truth[index]);
    return labels;
  }

  void Pretrain(LoopResult* result) {
    std::mt19937_64 rng(DeriveSeed(options_.seed, kPretrainStream, 0));
    double seconds = 0;
    for (const auto& object : result->pretraining_objects) {
      auto labels = TruthLabels(object);
      if (options_.pretraining == LoopOptions::Pretraining::kQuery) {
        // One query per object, as a trial draws it; only its attributes are labeled.
        const std::vector<int> query = DrawAttributes(object, &rng);
        for (std::size_t a = 0; a < labels.size(); ++a) {
          if (std::find(query.begin(), query.end(), static_cast<int>(a)) == query.end())
            labels[a] = -1;
        }
      }
      for (std::size_t b = 0; b < behaviors_.size(); ++b) {
        seconds += Cost(b);
        const DrawnTrial drawn = DrawTrial(library_, recorded_behavior_[b], object, &rng);
        if (drawn.instance < 0) continue;
        AddCollected(object, {recorded_behavior_[b], static_cast<std::size_t>(drawn.instance)},
                     labels);
      }
    }
    result->pretraining_cost_hours = seconds / 3600;
  }

  void Retrain(const std::set<int>& changed) {
    policies_.clear();
    object_labels_.clear();
    for (const auto& data : robot_.behaviors) {
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        auto& labels =
            object_labels_.try_emplace(data.object[i], attributes_.size(), std::int8_t{-1})
                .first->second;
        for (std::size_t a = 0; a < attributes_.size(); ++a) {
          if (data.labels[a][i] >= 0) labels[a] = data.labels[a][i];
        }
      }
    }
    if (!changed.empty()) {
      const std::vector<int> indices(changed.begin(), changed.end());
      learn::CrossValidationResult cv = learn::CrossValidate(robot_, indices, options_.learn);
      auto models = std::make_shared<learn::ModelSet>(
          learn::TrainModels(robot_, indices, cv, options_.learn));
      for (std::size_t s = 0; s < indices.size(); ++s) {
        const int a = indices[s];
        scores_[a].clear();
        for (const auto& score : cv.behaviors) {
          if (score.attribute == attributes_[a]) scores_[a].push_back(score);
        }
        owners_[a] = models;  // keeps the classifiers below alive
        predictions_.Clear(a);
        classifiers_[a].assign(behaviors_.size(), nullptr);
        for (std::size_t b = 0; b < behaviors_.size(); ++b) {
          const int mb = models->BehaviorIndex(behaviors_[b]);
          ONRAL_CHECK(mb >= 0);
          classifiers_[a][b] = &models->fused[mb][s];
        }
      }
    }
    learn::CrossValidationResult merged;
    for (const auto& scores : scores_)
      merged.behaviors.insert(merged.behaviors.end(), scores.begin(), scores.end());
    theta_ = learn::BuildObservationModel(robot_, merged, attributes_);
    if (options_.strategy == Strategy::kItrsCalibrated) {
      const auto& parts = options_.calibrated;
      const learn::ObservationModel shrunk =
          parts.shrink_theta ? ShrinkObservationModel(theta_) : theta_;
      std::vector<LabeledEvidence> evidence;
      for (const auto& trial : labeled_trials_) evidence.push_back(Evidence(shrunk, trial));
      reliability_ = parts.fit_reliability ? FitReliability(evidence) : 1.0;
      theta_ = TemperObservationModel(shrunk, reliability_);
    }
  }

  // P(y) of a query from the robot's labeled objects (add-one smoothed joint counts).
  std::vector<double> BaseRates(const std::vector<int>& query) const {
    const int Y = 1 << query.size();
    std::vector<double> counts(Y, 1.0);
    double total = Y;
    for (const auto& [object, labels] : object_labels_) {
      int y = 0;
      bool all = true;
      for (std::size_t k = 0; k < query.size(); ++k) {
        all = all && labels[query[k]] >= 0;
        if (labels[query[k]] == 1) y |= 1 << k;
      }
      if (all) counts[y] += 1, total += 1;
    }
    for (double& c : counts) c /= total;
    return counts;
  }

  // The initial belief of kItrsCalibrated's query.
  std::vector<double> Prior(const std::vector<int>& query) const {
    if (options_.calibrated.base_rate_prior) return BaseRates(query);
    return std::vector<double>(std::size_t{1} << query.size(), 1.0 / (1 << query.size()));
  }

  LabeledEvidence Evidence(const learn::ObservationModel& theta, const LabeledTrial& trial) const {
    LabeledEvidence e;
    e.prior = Prior(trial.query);
    e.answer = trial.answer;
    e.correct = trial.correct;
    for (const auto& [behavior, z] : trial.observations) {
      std::vector<std::array<double, 2>> per_attribute;
      for (std::size_t i = 0; i < trial.query.size(); ++i) {
        const auto* entry = theta.Find(attributes_[trial.query[i]], behaviors_[behavior]);
        ONRAL_CHECK(entry != nullptr);
        const bool zi = (z >> i) & 1;
        per_attribute.push_back({entry->Probability(false, zi), entry->Probability(true, zi)});
      }
      e.likelihoods.push_back(std::move(per_attribute));
    }
    return e;
  }

  // Builds (and for POMDP strategies solves) the policies of `queries` not cached yet.
  int PreparePolicies(const std::vector<TrialDraw>& draws, double* seconds,
                      CurvePoint* point = nullptr) {
    std::vector<std::vector<int>> missing;
    for (const auto& d : draws) {
      if (!policies_.count(d.query) &&
          std::find(missing.begin(), missing.end(), d.query) == missing.end()) {
        missing.push_back(d.query);
      }
    }
    std::sort(missing.begin(), missing.end());
    auto start = Clock::now();
    std::vector<QueryPolicy> built(missing.size());
    std::vector<SolverResult> solved(missing.size());
    ParallelFor(static_cast<int>(missing.size()), options_.num_threads, [&](int k) {
      std::vector<std::string> names;
      for (int a : missing[k]) names.push_back(attributes_[a]);
      OnralModelOptions model = QueryModelOptions(options_, std::move(names), behaviors_);
      if (options_.strategy == Strategy::kItrsCalibrated) model.prior = Prior(missing[k]);
      built[k].pomdp = std::make_unique<Pomdp>(BuildOnralModel(theta_, model));
      if (!IsRandom(options_.strategy)) {
        solved[k] = SolvePomdp(*built[k].pomdp, options_.solver);
        built[k].policy = std::move(solved[k].policy);
      }
    });
    if (point != nullptr && !IsRandom(options_.strategy) && !missing.empty()) {
      for (const auto& r : solved) {
        point->mean_lower_bound += r.lower_bound / missing.size();
        point->mean_upper_bound += r.upper_bound / missing.size();
        point->num_unconverged += r.termination != Termination::kConverged;
      }
    }
    for (std::size_t k = 0; k < missing.size(); ++k) policies_[missing[k]] = std::move(built[k]);
    *seconds += SecondsSince(start);
    return static_cast<int>(missing.size());
  }

  TrialDraw DrawQuery(const std::vector<std::string>& objects, std::mt19937_64* rng) const {
    TrialDraw d;
    d.object = objects[std::uniform_int_distribution<std::size_t>(0, objects.size() - 1)(*rng)];
    d.query = DrawAttributes(d.object, rng);
    return d;
  }

  // N of the object's labeled attributes (slots, ascending), drawn without replacement.
  std::vector<int> DrawAttributes(const std::string& object, std::mt19937_64* rng) const {
    const auto& truth = library_.truth.at(object);
    std::vector<int> slots;
    for (std::size_t a = 0; a < attributes_.size(); ++a) {
      if (truth[recorded_attribute_[a]] >= 0) slots.push_back(static_cast<int>(a));
    }
    ONRAL_CHECK(static_cast<int>(slots.size()) >= n_);
    for (int i = 0; i < n_; ++i) {
      std::uniform_int_distribution<std::size_t> pick(i, slots.size() - 1);
      std::swap(slots[i], slots[pick(*rng)]);
    }
    std::vector<int> query(slots.begin(), slots.begin() + n_);
    std::sort(query.begin(), query.end());
    return query;
  }

  std::vector<double> MarginalY(const std::vector<double>& belief) const {
    return plan::MarginalY(belief, n_);
  }

  // One trial under the current models and policies; `collected` receives what it sensed.
  TrialLog RunTrial(const TrialDraw& draw, std::mt19937_64* rng, std::vector<Collected>* collected,
                    long* steps) const {
    const QueryPolicy& qp = policies_.at(draw.query);
    const Pomdp& pomdp = *qp.pomdp;
    const int Y = 1 << n_;
    const int B = static_cast<int>(behaviors_.size());
    const auto& truth = library_.truth.at(draw.object);
    TrialLog log;
    log.object = draw.object;
    for (int i = 0; i < n_; ++i) {
      log.query.push_back(attributes_[draw.query[i]]);
      if (truth[recorded_attribute_[draw.query[i]]] == 1) log.truth |= 1 << i;
    }
    int state = log.truth;  // x0
    std::vector<double> belief = pomdp.initial_belief();
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::uniform_int_distribution<int> any;
    int answer = -1;
    for (int step = 0; answer < 0; ++step) {
      log.beliefs.push_back(MarginalY(belief));
      int action = -1;
      if (IsRandom(options_.strategy)) {
        std::vector<int> legal;
        for (int a = 0; a < B; ++a) {
          if (pomdp.legal(state, a)) legal.push_back(a);
        }
        if (!legal.empty()) {
          const int a = legal[any(*rng) % legal.size()];
          if (log.cost + Cost(a) <= options_.budget_seconds) action = a;
        }
      } else {
        const LoopStep next = ChooseLoopStep(pomdp, qp.policy, belief, state, step, log.cost,
                                             options_.max_steps, options_.max_trial_seconds);
        action = next.action;
        if (action < 0) {
          answer = next.answer;
          log.forced = next.forced;
          log.actions.push_back("report_" + Bits(answer, n_));
          break;
        }
      }
      if (action < 0) {
        const auto y = MarginalY(belief);
        answer = static_cast<int>(std::max_element(y.begin(), y.end()) - y.begin());
        log.forced = true;
        log.actions.push_back("report_" + Bits(answer, n_));
        break;
      }
      ++*steps;
      log.positive_reward_steps += pomdp.reward(state, action) > 0;
      log.actions.push_back(behaviors_[action]);
      log.cost += Cost(action);
      int observation = Y;  // none
      long instance = -1;
      if (unit(*rng) >= options_.failure_probability) {
        // Success: the most likely transition is the behavior's effect on x.
        state = LoopSuccessorState(pomdp, action, state);
        const DrawnTrial drawn = DrawTrial(library_, recorded_behavior_[action], draw.object, rng);
        if (drawn.instance >= 0) {
          observation = 0;
          for (int i = 0; i < n_; ++i) {
            const learn::FusedClassifier* classifier = classifiers_[draw.query[i]][action];
            ONRAL_CHECK(classifier != nullptr);
            if (predictions_.Predict(draw.query[i], recorded_behavior_[action], drawn, *classifier))
              observation |= 1 << i;
          }
          instance = drawn.instance;
          if (collected)
            collected->push_back({recorded_behavior_[action], static_cast<std::size_t>(instance)});
        }
      }
      log.recorded_trials.push_back(instance);
      log.observations.push_back(pomdp.observation_name(observation));
      // P(z | b, a) > 0 always with smoothed Theta; keep the belief rather than divide by 0.
      if (ObservationProbability(pomdp, belief, action, observation) > 0) {
        belief = UpdateBelief(pomdp, belief, action, observation);
      }
    }
    log.answer = answer;
    log.correct = answer == log.truth;
    return log;
  }

  LabeledTrial Labeled(const TrialDraw& draw, const TrialLog& log) const {
    LabeledTrial trial;
    trial.query = draw.query;
    trial.answer = log.answer;
    trial.correct = log.correct;
    for (std::size_t k = 0; k < log.observations.size(); ++k) {
      if (log.recorded_trials[k] < 0) continue;
      int z = 0;
      for (int i = 0; i < n_; ++i) z |= (log.observations[k][2 + i] == '1') << i;
      const int behavior = static_cast<int>(
          std::find(behaviors_.begin(), behaviors_.end(), log.actions[k]) - behaviors_.begin());
      trial.observations.push_back({behavior, z});
    }
    return trial;
  }

  // Runs one training batch; returns the attributes whose labeled data changed.
  std::set<int> TrainBatch(int batch, LoopResult* result, double* training_seconds) {
    const int count = options_.trials_per_batch;
    std::vector<TrialDraw> draws(count);
    std::vector<std::uint64_t> seeds(count);
    for (int t = 0; t < count; ++t) {
      const std::uint64_t index = static_cast<std::uint64_t>(batch - 1) * count + t;
      std::mt19937_64 rng(DeriveSeed(options_.seed, kTrainStream, index));
      draws[t] = DrawQuery(training_objects_, &rng);
      seeds[t] = rng();
    }
    double solve_seconds = 0;
    PreparePolicies(draws, &solve_seconds);
    std::vector<TrialLog> logs(count);
    std::vector<std::vector<Collected>> collected(count);
    std::vector<long> steps(count, 0);
    ParallelFor(count, options_.num_threads, [&](int t) {
      std::mt19937_64 rng(seeds[t]);
      logs[t] = RunTrial(draws[t], &rng, &collected[t], &steps[t]);
    });
    std::set<int> changed;
    for (int t = 0; t < count; ++t) {
      TrialLog& log = logs[t];
      log.phase = "train";
      log.batch = batch - 1;
      log.index = (batch - 1) * count + t;
      *training_seconds += log.cost;
      steps_ += steps[t];
      // Feedback: N = 1 the truth; N > 1 the values only when the answer was right.
      const std::vector<std::int8_t> labels =
          FeedbackLabels(draws[t].query, log.truth, log.correct, attributes_.size());
      // Every trial's feedback counts: a wrong N = 2 answer says which y it was not.
      // Unseen: the classifiers of this batch were trained with no label of the object for the
      // query.
      const auto known = object_labels_.find(log.object);
      const bool unseen = known == object_labels_.end() ||
                          std::none_of(draws[t].query.begin(), draws[t].query.end(),
                                       [&](int a) { return known->second[a] >= 0; });
      if (options_.strategy == Strategy::kItrsCalibrated &&
          (unseen || !options_.calibrated.fit_on_unseen_objects)) {
        labeled_trials_.push_back(Labeled(draws[t], log));
      }
      // Frozen perception: what the trial sensed is not kept.
      if (options_.strategy == Strategy::kRandomLegalOffline) collected[t].clear();
      for (const auto& c : collected[t]) {
        AddCollected(log.object, c, labels);
        for (int i = 0; i < n_; ++i) {
          if (labels[draws[t].query[i]] >= 0) changed.insert(draws[t].query[i]);
        }
      }
      result->trials.push_back(std::move(log));
    }
    return changed;
  }

  void Evaluate(int batch, CurvePoint* point, LoopResult* result) {
    const int count = options_.num_test_trials;
    std::vector<TrialDraw> draws(count);
    std::vector<std::uint64_t> seeds(count);
    for (int t = 0; t < count; ++t) {
      // Common random numbers: the same test objects and queries after every batch.
      std::mt19937_64 rng(DeriveSeed(options_.seed, kTestStream, t));
      draws[t] = DrawQuery(testing_objects_, &rng);
      seeds[t] = DeriveSeed(options_.seed, kTestStream + 16 * (batch + 1), t);
    }
    point->num_solves = PreparePolicies(draws, &point->solve_seconds, point);
    auto start = Clock::now();
    std::vector<TrialLog> logs(count);
    std::vector<long> steps(count, 0);
    ParallelFor(count, options_.num_threads, [&](int t) {
      std::mt19937_64 rng(seeds[t]);
      logs[t] = RunTrial(draws[t], &rng, nullptr, &steps[t]);
    });
    point->trial_seconds += SecondsSince(start);
    std::vector<int> right(attributes_.size(), 0), asked(attributes_.size(), 0);
    int correct = 0;
    double cost = 0;
    std::vector<double> answer_beliefs;
    std::vector<bool> answers_right;
    std::map<std::vector<int>, int> base_rate_answer;  // per query: the robot's most frequent y
    int base_rate_right = 0;
    for (int t = 0; t < count; ++t) {
      auto it = base_rate_answer.find(draws[t].query);
      if (it == base_rate_answer.end()) {
        const auto rates = BaseRates(draws[t].query);
        it = base_rate_answer
                 .emplace(draws[t].query,
                          std::max_element(rates.begin(), rates.end()) - rates.begin())
                 .first;
      }
      base_rate_right += logs[t].truth == it->second;
      answer_beliefs.push_back(std::clamp(logs[t].beliefs.back()[logs[t].answer], 0.0, 1.0));
      answers_right.push_back(logs[t].correct);
      point->mean_answer_belief += answer_beliefs.back() / count;
      point->mean_positive_reward_steps +=
          static_cast<double>(logs[t].positive_reward_steps) / count;
      correct += logs[t].correct;
      cost += logs[t].cost;
      steps_ += steps[t];
      for (int i = 0; i < n_; ++i) {
        ++asked[draws[t].query[i]];
        right[draws[t].query[i]] += logs[t].correct;
      }
    }
    point->base_rate_accuracy = count > 0 ? static_cast<double>(base_rate_right) / count : 0;
    point->calibration = CalibrationBins(answer_beliefs, answers_right);
    point->calibration_error = ExpectedCalibrationError(point->calibration);
    point->delta = options_.itrs.delta;
    point->reliability = reliability_;
    point->test_accuracy = count > 0 ? static_cast<double>(correct) / count : 0;
    point->mean_test_cost = count > 0 ? cost / count : 0;
    for (std::size_t a = 0; a < attributes_.size(); ++a) {
      point->attribute_accuracy.push_back(asked[a] > 0 ? static_cast<double>(right[a]) / asked[a]
                                                       : std::numeric_limits<double>::quiet_NaN());
    }
    // Theta beside the test observations; the majority-class rate of the test queries.
    std::map<std::pair<int, std::string>, std::size_t> check_index;
    for (std::size_t a = 0; a < attributes_.size(); ++a) {
      for (const auto& behavior : behaviors_) {
        const auto* entry = theta_.Find(attributes_[a], behavior);
        if (entry == nullptr) continue;
        check_index[{static_cast<int>(a), behavior}] = point->observation_checks.size();
        point->observation_checks.push_back({*entry});
      }
    }
    std::map<std::vector<int>, std::map<int, int>> truth_counts;
    for (int t = 0; t < count; ++t) {
      const TrialLog& log = logs[t];
      ++truth_counts[draws[t].query][log.truth];
      for (std::size_t k = 0; k < log.observations.size(); ++k) {
        if (log.recorded_trials[k] < 0) continue;
        const std::string& z = log.observations[k];  // z_<bits>, bit i at position 2 + i
        for (int i = 0; i < n_; ++i) {
          auto it = check_index.find({draws[t].query[i], log.actions[k]});
          if (it == check_index.end()) continue;
          auto& c = point->observation_checks[it->second];
          const bool zi = z[2 + i] == '1', yi = (log.truth >> i) & 1;
          (yi ? (zi ? c.test_tp : c.test_fn) : (zi ? c.test_fp : c.test_tn))++;
        }
      }
    }
    int majority = 0;
    for (const auto& [query, counts] : truth_counts) {
      int best = 0;
      for (const auto& [y, c] : counts) best = std::max(best, c);
      majority += best;
    }
    result->majority_rate = count > 0 ? static_cast<double>(majority) / count : 0;
    if (options_.keep_test_trials) {
      for (int t = 0; t < count; ++t) {
        logs[t].phase = "test";
        logs[t].batch = batch;
        logs[t].index = t;
        result->trials.push_back(std::move(logs[t]));
      }
    }
  }

  const learn::Dataset& recorded_;
  std::vector<std::string> attributes_;
  LoopOptions options_;
  TrialLibrary library_;
  PredictionCache predictions_;  // of classifiers_ on recorded instances
  int n_ = 1;
  std::vector<int> recorded_attribute_;         // slot -> recorded attribute index
  std::vector<std::string> behaviors_;          // POMDP behavior order
  std::vector<std::size_t> recorded_behavior_;  // POMDP behavior -> recorded index
  std::vector<std::string> objects_, training_objects_, testing_objects_;
  learn::Dataset robot_;
  // (behavior, object, recorded trial) -> robot instance, for merge_repeated_recordings.
  std::map<std::tuple<std::size_t, std::string, int>, std::size_t> instance_of_;
  std::vector<std::shared_ptr<learn::ModelSet>> owners_;  // [slot]: set holding its classifiers
  std::vector<std::vector<const learn::FusedClassifier*>> classifiers_;  // [slot][behavior]
  std::vector<std::vector<learn::Score>> scores_;                        // [slot]: behavior-level
  learn::ObservationModel theta_;
  std::map<std::vector<int>, QueryPolicy> policies_;
  // Per object, per slot: its label among the robot's instances (-1: none), as of the last
  // Retrain (the data this batch's classifiers were trained on).
  std::map<std::string, std::vector<std::int8_t>> object_labels_;
  std::vector<LabeledTrial> labeled_trials_;  // kItrsCalibrated: training trials and their feedback
  double reliability_ = 1;
  long steps_ = 0;
};

}  // namespace

OnralModelOptions QueryModelOptions(const LoopOptions& options, std::vector<std::string> attributes,
                                    const std::vector<std::string>& behaviors) {
  OnralModelOptions model;
  model.attributes = std::move(attributes);
  model.behaviors = behaviors;
  model.costs = options.costs;
  model.discount = options.discount;
  model.failure_probability = options.failure_probability;
  model.report_reward = options.report_reward;
  model.itrs = options.itrs;
  if (!IsShaped(options.strategy)) model.itrs.alpha = model.itrs.beta = 0;
  model.bounded_shaping = options.bounded_shaping;
  return model;
}

LoopStep ChooseLoopStep(const Pomdp& pomdp, const AlphaVectors& policy,
                        const std::vector<double>& belief, int state, int steps, double cost,
                        int max_steps, double max_trial_seconds) {
  LoopStep next;
  int action = -1;
  if (steps < max_steps && cost < max_trial_seconds) {
    double best = -std::numeric_limits<double>::infinity();
    for (const auto& v : policy.vectors) {
      if (!pomdp.legal(state, v.action)) continue;
      double value = 0;
      for (std::size_t s = 0; s < belief.size(); ++s) value += v.values[s] * belief[s];
      if (value > best) best = value, action = v.action;
    }
  }
  // Observations z_<y> for the 2^N values of y, then none; actions the behaviors, then report_<y>.
  const int reports = pomdp.num_observations() - 1;
  const int num_attributes = std::countr_zero(static_cast<unsigned>(reports));
  const int behaviors = pomdp.num_actions() - reports;
  if (action >= 0 && action < behaviors) {
    next.action = action;
  } else if (action >= behaviors) {
    next.answer = action - behaviors;
  } else {
    const auto y = MarginalY(belief, num_attributes);
    next.answer = static_cast<int>(std::max_element(y.begin(), y.end()) - y.begin());
    next.forced = true;
  }
  return next;
}

int LoopSuccessorState(const Pomdp& pomdp, int action, int state) {
  const auto& row = pomdp.transitions(action, state);
  return std::max_element(
             row.begin(), row.end(),
             [](const Transition& a, const Transition& b) { return a.probability < b.probability; })
      ->state;
}

std::vector<double> MarginalY(const std::vector<double>& belief, int num_attributes) {
  const int Y = 1 << num_attributes;
  std::vector<double> y(Y, 0.0);
  for (int s = 0; s + 1 < static_cast<int>(belief.size()); ++s) y[s % Y] += belief[s];
  return y;
}

std::vector<std::int8_t> FeedbackLabels(const std::vector<int>& query, int truth, bool correct,
                                        std::size_t num_slots, bool always_learn) {
  std::vector<std::int8_t> labels(num_slots, -1);
  if (query.size() == 1 || correct || always_learn) {
    for (std::size_t i = 0; i < query.size(); ++i) labels[query[i]] = (truth >> i) & 1;
  }
  return labels;
}

Strategy StrategyFromString(const std::string& name) {
  for (Strategy s : {Strategy::kRandomLegal, Strategy::kRandomLegalOffline,
                     Strategy::kRepeatedAssembly, Strategy::kItrs, Strategy::kItrsCalibrated}) {
    if (name == StrategyName(s)) return s;
  }
  throw std::invalid_argument(
      "unknown strategy '" + name +
      "': expected random-legal, random-legal-offline, repeated-assembly, itrs or itrs-calibrated");
}

std::string StrategyName(Strategy strategy) {
  switch (strategy) {
    case Strategy::kRandomLegal:
      return "random-legal";
    case Strategy::kRandomLegalOffline:
      return "random-legal-offline";
    case Strategy::kRepeatedAssembly:
      return "repeated-assembly";
    case Strategy::kItrs:
      return "itrs";
    case Strategy::kItrsCalibrated:
      return "itrs-calibrated";
  }
  return "?";
}

void LoopOptions::Validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("LoopOptions::" + what); };
  if (attributes_per_query < 1 || attributes_per_query > 4)
    fail("attributes_per_query must be in 1..4");
  if (num_batches < 0) fail("num_batches must be >= 0");
  if (trials_per_batch < 0) fail("trials_per_batch must be >= 0");
  if (num_test_trials < 0) fail("num_test_trials must be >= 0");
  if (budget_seconds < 0) fail("budget_seconds must be >= 0");
  if (max_steps < 1) fail("max_steps must be >= 1");
  if (!(failure_probability >= 0 && failure_probability < 1))
    fail("failure_probability must be in [0, 1)");
  if (num_threads < 1) fail("num_threads must be >= 1");
  solver.Validate();
}

LoopResult RunOnralLoop(const learn::Dataset& recorded, const std::vector<std::string>& attributes,
                        const LoopOptions& options, const LoopCallback& callback) {
  Loop loop(recorded, attributes, options);
  return loop.Run(callback);
}

}  // namespace onral::plan
