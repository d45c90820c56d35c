// onral-session chooses what the loop chooses: for the same data the test trains its own
// classifiers and Theta with learn's functions (the loop's retraining), builds and solves each
// query's POMDP itself, classifies each recorded trial itself, runs the belief updates and
// ChooseLoopStep, and compares every action, observation and answer of a live session with
// them, before and after a retraining.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "data/synth/recording_generator.h"
#include "extract/recordings.h"
#include "learn/artefacts.h"
#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/models.h"
#include "plan/belief.h"
#include "plan/experiment/loop.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/onral_model.h"
#include "plan/solver.h"
#include "session/session.h"
#include "session/trial_features.h"
#include "tests/testing/scratch.h"

namespace onral::session {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kAttributes = {"full", "heavy", "red"};

// 20 objects, each behavior once (the loop's pretraining), learned as onral-learn would leave
// the folder; the session reads its features, labels and attributes.
void MakeDatasetFolder(const fs::path& work) {
  synth::GeneratorOptions generator;
  generator.out_dir = work / "rec";
  generator.num_objects = 20;
  generator.num_trials = 1;
  generator.seed = 5;
  generator.behaviors = {synth::Behavior::kLook, synth::Behavior::kGrasp, synth::Behavior::kLift,
                         synth::Behavior::kShake};
  generator.threads = 2;
  synth::GenerateRecordings(generator);
  extract::ExtractOptions extract;
  extract.recordings_dir = work / "rec";
  extract.out_dir = work / "ds";
  extract.num_threads = 2;
  extract.behaviors = {"look"};
  extract.modalities = {extract::Modality::kColor};
  extract::ExtractRecordings(extract);
  extract.behaviors = {"grasp", "lift", "shake"};
  extract.modalities = {extract::Modality::kAudio, extract::Modality::kHaptics};
  extract::ExtractRecordings(extract);
  const learn::Dataset dataset =
      learn::LoadDataset(work / "ds" / "features", work / "ds" / "labels.csv");
  std::vector<int> indices;
  for (const auto& a : kAttributes) indices.push_back(dataset.AttributeIndex(a));
  learn::LearnOptions options;
  options.folds.num_folds = 3;
  const learn::CrossValidationResult cv = learn::CrossValidate(dataset, indices, options);
  learn::SaveModels(learn::TrainModels(dataset, indices, cv, options), work / "ds" / "models");
  learn::WriteAttributes(work / "ds" / "attributes.txt", kAttributes);
  learn::WriteObservationModel(work / "ds" / "observation_model.csv",
                               learn::BuildObservationModel(dataset, cv, kAttributes));
  WriteFileAtomically(work / "ds" / learn::kLearnCompleteFile,
                      "attributes.txt\nmodels/\nobservation_model.csv\n");
}

// What the test computes on its own: the robot's data, classifiers and Theta, as the loop has them.
struct Expected {
  learn::Dataset dataset;
  std::vector<int> indices;            // slot -> dataset attribute
  std::vector<std::string> behaviors;  // the POMDP's behaviors (dataset order)
  std::vector<learn::Score> scores;    // behavior-level, per slot in slot order
  std::map<int, std::shared_ptr<const learn::ModelSet>>
      models;  // slot -> the models it was last trained in
  learn::ObservationModel theta;
  double delta = 0;
};

// The loop's retraining of `changed` slots: one cross-validation over them, the other slots'
// scores kept, Theta from all scores in slot order.
void Retrain(const std::set<int>& changed, const learn::LearnOptions& options, Expected* e) {
  std::vector<int> indices;
  for (int s : changed) indices.push_back(e->indices[s]);
  const learn::CrossValidationResult cv = learn::CrossValidate(e->dataset, indices, options);
  const auto models =
      std::make_shared<const learn::ModelSet>(learn::TrainModels(e->dataset, indices, cv, options));
  std::vector<learn::Score> merged;
  for (int s = 0; s < static_cast<int>(kAttributes.size()); ++s) {
    const auto& source = changed.count(s) ? cv.behaviors : e->scores;
    for (const auto& score : source) {
      if (score.attribute == kAttributes[s]) merged.push_back(score);
    }
    if (changed.count(s)) e->models[s] = models;
  }
  e->scores = merged;
  learn::CrossValidationResult all;
  all.behaviors = merged;
  e->theta = learn::BuildObservationModel(e->dataset, all, kAttributes);
  // IE's delta of the generation (auto): 1 + the most instances of one behavior at retraining.
  std::size_t most = 0;
  for (const auto& data : e->dataset.behaviors) most = std::max(most, data.num_instances());
  e->delta = static_cast<double>(most + 1);
}

void ExpectSameTheta(const learn::ObservationModel& expected, const fs::path& file) {
  const learn::ObservationModel actual = learn::ReadObservationModel(file);
  ASSERT_EQ(actual.entries.size(), expected.entries.size()) << file;
  for (std::size_t i = 0; i < expected.entries.size(); ++i) {
    const auto &a = actual.entries[i], &b = expected.entries[i];
    EXPECT_EQ(a.attribute, b.attribute);
    EXPECT_EQ(a.behavior, b.behavior);
    EXPECT_NEAR(a.tp, b.tp, 1e-9) << a.attribute << " " << a.behavior;
    EXPECT_NEAR(a.fp, b.fp, 1e-9) << a.attribute << " " << a.behavior;
    EXPECT_NEAR(a.fn, b.fn, 1e-9) << a.attribute << " " << a.behavior;
    EXPECT_NEAR(a.tn, b.tn, 1e-9) << a.attribute << " " << a.behavior;
    EXPECT_NEAR(a.kappa, b.kappa, 1e-9) << a.attribute << " " << a.behavior;
    EXPECT_EQ(a.n_labeled, b.n_labeled) << a.attribute << " " << a.behavior;
  }
}

class SessionChoiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ = testing::ScratchDir("session_choice");
    MakeDatasetFolder(work_);
    options_.state_dir = work_ / "state";
    options_.dataset_dir = work_ / "ds";
    options_.loop.costs = plan::Cy101Costs();
    options_.loop.itrs.alpha = 1;
    options_.loop.itrs.beta = 40;
    options_.loop.auto_delta = true;
    options_.loop.learn.folds.num_folds = 3;
    options_.batch = 1000;  // retrained only on request
    robot_.out_dir = work_ / "live";
    robot_.num_objects = 40;
    robot_.seed = 5;
    learn_ = options_.loop.learn;
    learn_.num_threads = 1;
    learn_.folds.seed = plan::DeriveSeed(options_.loop.seed, 0, 0);  // the loop's fold seed
    e_.dataset = learn::LoadDataset(work_ / "ds" / "features", work_ / "ds" / "labels.csv");
    for (const auto& a : kAttributes) e_.indices.push_back(e_.dataset.AttributeIndex(a));
    for (const auto& data : e_.dataset.behaviors) e_.behaviors.push_back(data.behavior);
  }

  double Cost(int behavior) const {
    auto it = options_.loop.costs.find(e_.behaviors[behavior]);
    if (it == options_.loop.costs.end())
      it = options_.loop.costs.find(plan::BehaviorRole(e_.behaviors[behavior]));
    return it->second;
  }

  // One query asked of `session` and followed step by step with the test's own choices;
  // `fail_at`: the step answered with failed. Returns the number of actions. Adds what was
  // sensed, labeled by the feedback rule, to the test's dataset and `changed`.
  int FollowQuery(Session* session, const std::string& object, std::vector<int> slots, int fail_at,
                  int trial_base, std::set<int>* changed) {
    std::sort(slots.begin(), slots.end());
    plan::OnralModelOptions model;
    for (int s : slots) model.attributes.push_back(kAttributes[s]);
    model.behaviors = e_.behaviors;
    model.costs = options_.loop.costs;
    model.itrs = options_.loop.itrs;
    model.itrs.delta = e_.delta;
    const plan::Pomdp pomdp = plan::BuildOnralModel(e_.theta, model);
    const plan::AlphaVectors policy = plan::SolvePomdp(pomdp, options_.loop.solver).policy;
    const int n = static_cast<int>(slots.size());
    const double max_seconds = 4 * (n == 1 ? 50.0 : 80.0);  // the loop's default budget
    json request = {{"cmd", "query"}, {"object", object}, {"attributes", json::array()}};
    for (int s : slots) request["attributes"].push_back(kAttributes[s]);
    json reply = json::parse(session->Handle(request.dump()));
    std::vector<double> belief = pomdp.initial_belief();
    int state = 0, steps = 0;
    double cost = 0;
    struct Sensed {
      int behavior;
      TrialKey key;
      std::vector<std::vector<double>> rows;
    };
    std::vector<Sensed> sensed;
    while (true) {
      const plan::LoopStep next = plan::ChooseLoopStep(pomdp, policy, belief, state, steps, cost,
                                                       options_.loop.max_steps, max_seconds);
      if (next.action < 0) {
        EXPECT_FALSE(reply.contains("action"))
            << object << " step " << steps << ": " << reply.dump();
        EXPECT_EQ(reply["forced"].get<bool>(), next.forced);
        const std::vector<double> y = plan::MarginalY(belief, n);
        for (int i = 0; i < n; ++i) {
          EXPECT_EQ(reply["answer"][kAttributes[slots[i]]].get<bool>(),
                    ((next.answer >> i) & 1) == 1)
              << object;
          double marginal = 0;
          for (std::size_t v = 0; v < y.size(); ++v) marginal += ((v >> i) & 1) ? y[v] : 0.0;
          EXPECT_NEAR(reply["belief"][kAttributes[slots[i]]].get<double>(), marginal, 1e-9)
              << object;
        }
        int truth = 0;
        json values = json::object();
        for (int i = 0; i < n; ++i) {
          const bool value = Label(object, kAttributes[slots[i]]);
          values[kAttributes[slots[i]]] = value;
          truth |= value ? 1 << i : 0;
        }
        const json labeled =
            json::parse(session->Handle(json{{"cmd", "label"}, {"values", values}}.dump()));
        EXPECT_EQ(labeled["correct"].get<bool>(), truth == next.answer) << labeled.dump();
        EXPECT_EQ(labeled["added"].get<int>(), static_cast<int>(sensed.size()));
        const auto slot_labels =
            plan::FeedbackLabels(slots, truth, truth == next.answer, kAttributes.size());
        std::vector<std::int8_t> labels(e_.dataset.attributes.size(), -1);
        for (std::size_t s = 0; s < kAttributes.size(); ++s) labels[e_.indices[s]] = slot_labels[s];
        for (const auto& s : sensed) {
          std::vector<std::span<const double>> rows;
          for (const auto& row : s.rows) rows.emplace_back(row.data(), row.size());
          learn::AddInstance(&e_.dataset.behaviors[s.behavior], s.key.object, s.key.trial, rows,
                             labels);
          for (int slot : slots) {
            if (slot_labels[slot] >= 0) changed->insert(slot);
          }
        }
        return steps;
      }
      EXPECT_EQ(reply.value("action", std::string("(an answer)")), e_.behaviors[next.action])
          << object << " step " << steps << ": " << reply.dump();
      if (!reply.contains("action")) return steps;
      const int action = next.action;
      int observation = 1 << n;  // none
      if (steps == fail_at) {
        reply = json::parse(session->Handle(R"({"cmd":"failed"})"));
      } else {
        const fs::path dir = synth::GenerateTrial(
            robot_, object, synth::BehaviorFromString(e_.behaviors[action]), trial_base + steps);
        reply = json::parse(
            session->Handle(json{{"cmd", "observed"}, {"trial_dir", dir.string()}}.dump()));
        // The test's own extraction (its own cache) and classification with its own models.
        const auto& data = e_.dataset.behaviors[action];
        const TrialKey key = ParseTrialDir(dir);
        const TrialFeatures features =
            ExtractTrial(dir, key, data.modalities, data.widths, work_ / "test_extract", 1);
        plan::DrawnTrial drawn;
        drawn.instance = 0;
        for (const auto& row : features.rows) drawn.rows.emplace_back(row.data(), row.size());
        std::vector<const learn::FusedClassifier*> classifiers;
        for (int s : slots) {
          const learn::ModelSet& m = *e_.models.at(s);
          classifiers.push_back(
              &m.fused[m.BehaviorIndex(e_.behaviors[action])][m.AttributeIndex(kAttributes[s])]);
        }
        observation = plan::ObserveTrial(classifiers, drawn);
        state = plan::LoopSuccessorState(pomdp, action, state);
        sensed.push_back({action, key, features.rows});
      }
      cost += Cost(action);
      if (plan::ObservationProbability(pomdp, belief, action, observation) > 0) {
        belief = plan::UpdateBelief(pomdp, belief, action, observation);
      }
      ++steps;
      const json status = json::parse(session->Handle(R"({"cmd":"status"})"));
      EXPECT_EQ(status["pending"]["steps"].back()["observation"].get<std::string>(),
                pomdp.observation_name(observation))
          << object << " step " << steps;
      ++observations_;
    }
  }

  bool Label(const std::string& object, const std::string& attribute) {
    return labels_.at(object).at(attribute);
  }

  fs::path work_;
  SessionOptions options_;
  synth::GeneratorOptions robot_;
  learn::LearnOptions learn_;
  Expected e_;
  std::map<std::string, std::map<std::string, bool>> labels_;
  int observations_ = 0;
};

TEST_F(SessionChoiceTest, ActionsObservationsAndAnswersAreTheLoops) {
  // The truth of the robot's 40 objects, from the generator's labels.csv.
  {
    synth::GeneratorOptions all = robot_;
    all.out_dir = work_ / "truth";
    all.num_trials = 1;
    all.behaviors = {synth::Behavior::kLook};
    synth::GenerateRecordings(all);
    std::istringstream in(ReadFile(work_ / "truth" / "labels.csv"));
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      const auto c1 = line.find(','), c2 = line.rfind(',');
      labels_[line.substr(0, c1)][line.substr(c1 + 1, c2 - c1 - 1)] = line.substr(c2 + 1) == "1";
    }
  }
  auto session = Session::Open(options_);
  // Generation 0: every attribute, as the loop trains after pretraining.
  Retrain({0, 1, 2}, learn_, &e_);
  ExpectSameTheta(e_.theta, options_.state_dir / "gen_0" / "observation_model.csv");
  std::set<int> changed;
  int actions = 0;
  for (int q = 0; q < 9; ++q) {
    const std::string object = synth::ObjectName(21 + q);
    const std::vector<int> slots = q == 8 ? std::vector<int>{0, 2} : std::vector<int>{q % 3};
    actions += FollowQuery(session.get(), object, slots,
                           q == 4   ? 0
                           : q == 7 ? 1
                                    : -1,
                           1000 + 60 * q, &changed);
  }
  EXPECT_GT(actions, 9) << "the policies hardly acted: the comparison saw too few steps";
  ASSERT_FALSE(changed.empty());
  // A retraining of the attributes whose labeled data changed, then the same comparison.
  const json retrained = json::parse(session->Handle(R"({"cmd":"retrain"})"));
  Retrain(changed, learn_, &e_);
  ExpectSameTheta(e_.theta, options_.state_dir / "gen_1" / "observation_model.csv");
  EXPECT_EQ(retrained["retrained"]["retrained"].size(), changed.size()) << retrained.dump();
  std::set<int> after;
  for (int q = 0; q < 6; ++q) {
    const std::string object = synth::ObjectName(30 + q);
    actions += FollowQuery(session.get(), object, {q % 3}, q == 2 ? 0 : -1, 2000 + 60 * q, &after);
  }
  // A restarted session on the same state chooses the same (policies and Theta read back).
  session.reset();
  session = Session::Open(options_);
  FollowQuery(session.get(), synth::ObjectName(38), {1}, -1, 3000, &after);
  std::printf("session_choice_test: %d actions and %d observations compared\n", actions,
              observations_);
}

}  // namespace
}  // namespace onral::session
