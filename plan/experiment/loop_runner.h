#pragma once

// One run of Algorithm 1 behind RunOnralLoop(), internal to plan/experiment/. The runner's
// members are defined by part: setup and batches (loop_runner.cc), simulated trials
// (loop_trial.cc), the robot's learning (loop_training.cc) and the test trials
// (loop_evaluation.cc).

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "learn/dataset.h"
#include "learn/models.h"
#include "learn/observation_model.h"
#include "plan/alpha_vectors.h"
#include "plan/experiment/belief_calibration.h"
#include "plan/experiment/loop.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/experiment/strategy_rules.h"
#include "plan/pomdp.h"

namespace onral::plan::internal {

using Clock = std::chrono::steady_clock;
inline double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Random streams (DeriveSeed's `stream`).
constexpr std::uint64_t kSplitStream = 1, kPretrainStream = 2, kTrainStream = 3, kTestStream = 4,
                        kValidationStream = 5;

// Runs fn(i) for i in [0, n) on up to `threads` threads (at least one); rethrows the
// exception of the lowest-numbered failed call.
void ParallelFor(int n, int threads, const std::function<void(int)>& fn);

// The policy of one query under the current models.
struct QueryPolicy {
  std::unique_ptr<Pomdp> pomdp;
  AlphaVectors policy;  // empty for Random Legal
};

// What a trial collected: behavior (recorded index) and the recorded instance drawn.
struct Collected {
  std::size_t behavior = 0;
  std::size_t instance = 0;
};

struct TrialDraw {
  std::string object;
  std::vector<int> query;  // attribute slots, ascending
};

// Where a simulated trial stands: x, the belief over the POMDP's states, the log so far.
struct TrialProgress {
  int state = 0;
  std::vector<double> belief;
  TrialLog log;
};

class LoopRunner {
 public:
  // @throws std::invalid_argument for bad options, unknown attributes or missing costs.
  LoopRunner(const learn::Dataset& recorded, const std::vector<std::string>& attributes,
             const LoopOptions& options);

  LoopResult Run(const LoopCallback& callback);

 private:
  // Setup (loop_runner.cc).
  void ResolveAttributes();
  void ResolveBehaviors();
  void InitRobotDataset();
  void Split(LoopResult* result);
  void SelectObjects();
  double AutoDelta(std::size_t third) const;
  void SetAsideValidation(LoopResult* result) const;

  // Simulated trials (loop_trial.cc).
  double Cost(std::size_t behavior) const;
  TrialDraw DrawQuery(const std::vector<std::string>& objects, std::mt19937_64* rng) const;
  std::vector<int> DrawAttributes(const std::string& object, std::mt19937_64* rng) const;
  std::vector<double> MarginalY(const std::vector<double>& belief) const;
  int PreparePolicies(const std::vector<TrialDraw>& draws, double* seconds,
                      CurvePoint* point = nullptr);
  std::vector<TrialLog> RunTrials(const std::vector<TrialDraw>& draws,
                                  const std::vector<std::uint64_t>& seeds,
                                  std::vector<std::vector<Collected>>* collected);
  TrialLog RunTrial(const TrialDraw& draw, std::mt19937_64* rng, std::vector<Collected>* collected,
                    long* steps) const;
  TrialLog StartTrial(const TrialDraw& draw) const;
  LoopStep NextStep(const QueryPolicy& qp, const std::vector<int>& query,
                    const TrialProgress& trial, int step, std::mt19937_64* rng) const;
  void Perform(const TrialDraw& draw, const Pomdp& pomdp, int action, std::mt19937_64* rng,
               TrialProgress* trial, std::vector<Collected>* collected) const;
  int Observe(const std::vector<int>& query, int action, const DrawnTrial& drawn) const;

  // The robot's data, classifiers and Theta (loop_training.cc).
  std::vector<std::int8_t> TruthLabels(const std::string& object) const;
  void AddCollected(const std::string& object, const Collected& c,
                    const std::vector<std::int8_t>& labels);
  void Pretrain(LoopResult* result);
  std::set<int> TrainBatch(int batch, LoopResult* result, double* training_seconds);
  void LearnFromTrial(const TrialDraw& draw, const TrialLog& log, std::vector<Collected>* collected,
                      std::set<int>* changed);
  LabeledTrial Labeled(const TrialDraw& draw, const TrialLog& log) const;
  void Retrain(const std::set<int>& changed);
  void RecordObjectLabels();
  void TrainClassifiers(const std::set<int>& changed);
  void UpdateTheta();
  std::vector<double> Prior(const std::vector<int>& query) const;

  // The test trials after each batch (loop_evaluation.cc).
  void Evaluate(int batch, CurvePoint* point, LoopResult* result);
  void ScoreAnswers(const std::vector<TrialDraw>& draws, const std::vector<TrialLog>& logs,
                    CurvePoint* point) const;
  double BaseRateAccuracy(const std::vector<TrialDraw>& draws,
                          const std::vector<TrialLog>& logs) const;
  std::vector<CurvePoint::ObservationCheck> ObservationChecks(
      const std::vector<TrialDraw>& draws, const std::vector<TrialLog>& logs) const;

  const learn::Dataset& recorded_;
  std::vector<std::string> attributes_;
  LoopOptions options_;
  TrialLibrary library_;
  PredictionCache predictions_;  // of classifiers_ on recorded instances
  int n_ = 1;
  std::vector<int> recorded_attribute_;         // slot -> recorded attribute index
  std::vector<std::string> behaviors_;          // POMDP behavior order
  std::vector<std::size_t> recorded_behavior_;  // POMDP behavior -> recorded index
  std::vector<double> costs_;                   // per POMDP behavior, seconds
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
  ObjectLabels object_labels_;
  std::vector<LabeledTrial> labeled_trials_;  // kItrsCalibrated: training trials and their feedback
  std::set<std::pair<std::string, int>> earlier_queries_;  // (object, slot) of earlier batches
  double reliability_ = 1;
  long steps_ = 0;
};

}  // namespace onral::plan::internal
