#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/observation_model.h"
#include "plan/alpha_vectors.h"
#include "plan/experiment/belief_calibration.h"
#include "plan/itrs_reward.h"
#include "plan/onral_model.h"
#include "plan/pomdp.h"
#include "plan/solver.h"

namespace onral::plan {

/// How the robot chooses behaviors (docs/design.md, "Experiment protocol"):
///   kRandomLegal         legal behaviors at random within a budget, retrained after every batch;
///   kRandomLegalOffline  the same with the perception models frozen after pretraining (the
///                        paper's other reading of its Random Legal baseline);
///   kRepeatedAssembly    the POMDP without shaping, rebuilt after every batch;
///   kItrs                the POMDP with the paper's shaping (Eqs. 4-6);
///   kItrsCalibrated      ITRS whose belief means what it says: Theta tempered by the reliability
///                        the feedback of the robot's own training trials shows (FitReliability),
///                        bounded shaping; optionally a prior from the base rates of its labeled
///                        objects and Theta shrunk across behaviors (LoopOptions::calibrated).
enum class Strategy {
  kRandomLegal,
  kRandomLegalOffline,
  kRepeatedAssembly,
  kItrs,
  kItrsCalibrated
};
/// "random-legal", "random-legal-offline", "repeated-assembly", "itrs", "itrs-calibrated".
/// @throws std::invalid_argument naming the values.
Strategy StrategyFromString(const std::string& name);
std::string StrategyName(Strategy strategy);
/// The strategies that plan without a POMDP policy (Random Legal and its offline reading).
inline bool IsRandom(Strategy s) {
  return s == Strategy::kRandomLegal || s == Strategy::kRandomLegalOffline;
}
/// The strategies whose reward carries ITRS's shaping.
inline bool IsShaped(Strategy s) { return s == Strategy::kItrs || s == Strategy::kItrsCalibrated; }

/// The solver settings of LoopOptions::solver (see there).
inline SolverOptions LoopSolverOptions() {
  SolverOptions options;
  options.target_gap = 0.02;
  options.max_seconds = 30.0;
  options.max_iterations = 30;
  options.tuning.lower_trial_period = 0;
  options.tuning.prune_backup_actions = false;  // as published (the vectors kept depend on it)
  return options;
}

/// Options of RunOnralLoop(): one run of Algorithm 1 (one strategy, one seed).
struct LoopOptions {
  Strategy strategy = Strategy::kItrs;
  int attributes_per_query = 1;  // N
  int num_batches = 10;          // training batches after pretraining
  int trials_per_batch = 0;      // 0: 40 for N = 1, 50 for N = 2
  int num_test_trials = 1000;    // evaluation after pretraining and after every batch
  double budget_seconds = 0;     // Random Legal's exploration budget; 0: 50 (N = 1), 80 (N = 2)
  /// POMDP strategies report the most likely y after this many actions or seconds (a safety
  /// net for an unconverged policy; 0 seconds: 4 x the budget).
  int max_steps = 60;
  double max_trial_seconds = 0;
  std::map<std::string, double> costs;  // seconds per behavior (name or role)
  double discount = 0.99;
  double failure_probability = 0.05;
  double report_reward = 300;
  ItrsOptions itrs;  // alpha, beta, delta; only kItrs and kItrsCalibrated use alpha and beta
  /// delta from the run instead of itrs.delta: 1 + the most recordings of one behavior on the
  /// pretraining and training objects, the largest count IE can ever see in this run, so IE
  /// spans [0, 1) on the paper's scale whatever the dataset's size.
  bool auto_delta = false;
  /// OnralModelOptions::bounded_shaping (always on for kItrsCalibrated).
  bool bounded_shaping = false;
  /// Pretraining labels: kAllAttributes labels every pretraining recording for every attribute;
  /// kQuery (the paper's reading) draws one query per pretraining object, as a trial would,
  /// and labels its recordings for the queried attributes only.
  enum class Pretraining { kAllAttributes, kQuery } pretraining = Pretraining::kAllAttributes;
  /// The parts of kItrsCalibrated (docs/experiments.md gives what each measured to bring).
  struct Calibrated {
    bool base_rate_prior = false;  // initial belief from the robot's labeled objects, else uniform
    bool shrink_theta = false;     // ShrinkObservationModel()
    bool fit_reliability = true;   // FitReliability() on the labeled training trials, else 1
    /// Fit only on trials whose object the classifiers had no label of for the query (as a
    /// test object is); else on every labeled training trial.
    bool fit_on_unseen_objects = true;
  } calibrated;
  /// Evaluate on validation objects (for choosing hyperparameters): a seeded third of the
  /// training objects is set aside and evaluated on; the test objects are not touched.
  bool evaluate_on_validation = false;
  /// Inside the loop: an iteration limit (deterministic) and a loose gap; max_seconds is only
  /// a safety net (hitting it would make the run depend on the machine's speed).
  /// lower_trial_period 0: as the published runs were made (N <= 2 gains nothing from it).
  SolverOptions solver = LoopSolverOptions();
  learn::LearnOptions learn;  // fold seed is set from `seed`
  std::uint64_t seed = 1;
  int num_threads = 1;            // trials, solves and learning; any count gives the same result
  bool keep_test_trials = false;  // also return the evaluation trials (large)
  bool keep_dataset = false;      // return the robot's final dataset (tests)
  /// The simulator can only replay an object's few recorded trials: performing a behavior
  /// again on the same recording updates that instance's labels instead of adding a copy
  /// (so IE counts distinct labeled recordings). Off: every performed behavior is a new
  /// instance, as the paper counts them.
  bool merge_repeated_recordings = true;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// One trial (paper Table III): the belief over y (2^N values, bit i = queried attribute i)
/// before each action, the report included; the observation of each exploratory action
/// ("z_<bits>" or "none").
struct TrialLog {
  std::string phase;  // "train" or "test"
  int batch = 0;      // policies of this batch (0 = after pretraining)
  int index = 0;
  std::string object;
  std::vector<std::string> query;
  int truth = 0;  // y, bit i = value of query[i]
  std::vector<std::string> actions, observations;
  std::vector<long> recorded_trials;  // instance drawn per action (-1: failed, nothing sensed)
  std::vector<std::vector<double>> beliefs;  // actions.size() entries
  int answer = 0;
  bool correct = false;
  bool forced = false;            // reported because of the budget or the step limit
  double cost = 0;                // seconds of exploration
  int positive_reward_steps = 0;  // actions whose shaped reward in the true state was > 0
};

/// A point of the learning curve, after training batch `batch` (0: after pretraining).
struct CurvePoint {
  int batch = 0;
  double training_cost_hours = 0;  // cumulative, training trials only (pretraining excluded)
  double test_accuracy = 0;
  double mean_test_cost = 0;  // seconds per test trial
  /// Accuracy of the test trials that queried each attribute (N = 1: per attribute; N = 2:
  /// each trial counts for both of its attributes). NaN when none did.
  std::vector<double> attribute_accuracy;
  /// Theta of this batch (what the planner believes) beside what the classifiers did on the
  /// test trials: per (attribute, behavior), the confusion counts (truth x observation) of the
  /// test trials' successful actions. N = 1: each observation counts once; N = 2: once per
  /// queried attribute (its bit of z).
  struct ObservationCheck {
    learn::ObservationModelEntry theta;
    int test_tp = 0, test_fp = 0, test_fn = 0, test_tn = 0;
  };
  std::vector<ObservationCheck> observation_checks;
  int num_solves = 0;  // POMDPs solved for this batch's policies
  /// Mean over this batch's solves of the solver's bounds on V(b0) and solves that stopped
  /// at the iteration limit (unconverged).
  double mean_lower_bound = 0, mean_upper_bound = 0;
  int num_unconverged = 0;
  /// Calibration of the test trials: bins of the belief in the reported answer just before
  /// the report (CalibrationBins) and their expected calibration error.
  std::vector<CalibrationBin> calibration;
  double calibration_error = 0;
  double mean_answer_belief = 0;
  /// Mean per test trial of TrialLog::positive_reward_steps (the shaping's loop at work).
  double mean_positive_reward_steps = 0;
  /// Accuracy of answering, on the same test trials, the most frequent value (joint, for
  /// N > 1) among the robot's own labeled objects: the majority class the robot can know,
  /// where LoopResult::majority_rate reads the test objects' own labels.
  double base_rate_accuracy = 0;
  double delta = 0;            // of IE in this batch's models
  double reliability = 1;      // kItrsCalibrated's fitted reliability (1 for the others)
  int reliability_trials = 0;  // the labeled training trials that reliability was fitted on
  double learn_seconds = 0, solve_seconds = 0, trial_seconds = 0;
};

struct LoopResult {
  std::vector<std::string> attributes;
  std::vector<std::string> behaviors;  // the POMDP's exploratory actions
  /// testing_objects are the validation objects under LoopOptions::evaluate_on_validation.
  std::vector<std::string> pretraining_objects, training_objects, testing_objects;
  double pretraining_cost_hours = 0;
  /// Accuracy of always answering each attribute's most frequent value among the test trials
  /// (N > 1: per query, the most frequent joint value): the majority-class rate.
  double majority_rate = 0;
  std::vector<CurvePoint> curve;  // num_batches + 1 points
  std::vector<TrialLog> trials;   // every training trial, then (if kept) the test trials
  long num_simulated_steps = 0;
  std::size_t final_instances = 0;  // in the robot's dataset at the end
  /// The robot's dataset at the end: pretraining instances first, then each training trial's
  /// sensed instances in trial order. Filled only when LoopOptions::keep_dataset.
  learn::Dataset dataset;
};

/// What a POMDP strategy does at one step of a trial (RunOnralLoop()'s rule, shared with live
/// sessions): `action` a behavior index, or -1 when it reports `answer` (y, bit i = queried
/// attribute i); `forced` when the report came from the step or time limit, not the policy.
struct LoopStep {
  int action = -1;
  int answer = -1;
  bool forced = false;
};

/// The step after `steps` actions costing `cost` seconds: the action of the policy's best
/// vector at `belief` among those legal in the robot's state x = `state`; past `max_steps`
/// or `max_trial_seconds`, or when no vector is legal, the most likely y of the belief.
LoopStep ChooseLoopStep(const Pomdp& pomdp, const AlphaVectors& policy,
                        const std::vector<double>& belief, int state, int steps, double cost,
                        int max_steps, double max_trial_seconds);

/// Resolves the defaults of `options` that depend on N (attributes_per_query) and the strategy,
/// as RunOnralLoop() does: trials_per_batch, budget_seconds and max_trial_seconds when 0, the
/// fold seed from `seed`, learn's threads, no shaping weights for unshaped strategies, bounded
/// shaping for kItrsCalibrated.
void ApplyRunDefaults(LoopOptions* options);

/// The On-RAL model of a query over `attributes` (in the model's order) as the loop builds it
/// from `options`: the behaviors, costs, discount, failures, report reward, bounded shaping and
/// ITRS weights (zero unless the strategy shapes). Delta and the prior are the caller's.
OnralModelOptions QueryModelOptions(const LoopOptions& options, std::vector<std::string> attributes,
                                    const std::vector<std::string>& behaviors);

/// x after a successful `action` in `state`: its most likely transition.
int LoopSuccessorState(const Pomdp& pomdp, int action, int state);

/// P(y) of an On-RAL belief over x<k>_<y> and term (2^num_attributes values).
std::vector<double> MarginalY(const std::vector<double>& belief, int num_attributes);

/// The feedback rule: the labels (per attribute slot of `num_slots`; -1 unknown) a trial of
/// `query` (slots) with true y `truth` adds. One attribute: the truth; more: the values only
/// when the answer was right, unless `always_learn`.
std::vector<std::int8_t> FeedbackLabels(const std::vector<int>& query, int truth, bool correct,
                                        std::size_t num_slots, bool always_learn = false);

using LoopCallback = std::function<void(const CurvePoint&)>;

/// Runs Algorithm 1: seeded object split into thirds over the objects labeled for every
/// attribute; pretraining (every behavior once per pretraining object, labeled as
/// LoopOptions::pretraining says); then batches of training trials whose collected features
/// join the robot's dataset with the labels the feedback gives (N = 1: the truth; N = 2: the
/// values only when the answer was right; kRandomLegalOffline keeps none); after pretraining
/// and each batch: retrain the classifiers of the attributes whose data changed, recompute
/// Theta and IE, solve the POMDP of each query when first needed, and evaluate on
/// `num_test_trials` test trials, which add no data.
/// `recorded` holds every recorded trial with its labels; `attributes` are the learnable ones.
/// @throws std::invalid_argument for bad options, unknown attributes or missing costs.
LoopResult RunOnralLoop(const learn::Dataset& recorded, const std::vector<std::string>& attributes,
                        const LoopOptions& options, const LoopCallback& callback = {});

}  // namespace onral::plan
