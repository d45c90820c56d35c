// onral-session chooses what the loop chooses: for the same data the test trains its own
// classifiers and Theta with learn's functions (the loop's retraining), builds and solves each
// query's POMDP itself, classifies each recorded trial itself, runs the belief updates and
// ChooseLoopStep, and compares every action, observation and answer of a live session with
// them, before and after a retraining; for itrs-calibrated also the trials its reliability is
// fitted on and the tempered Theta it plans with. The random strategies are checked for what
// their draws must satisfy: legal, within the budget, the same after a restart, and (offline)
// nothing learned.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "data/synth/recording_generator.h"
#include "extract/recordings.h"
#include "learn/artefacts.h"
#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/models.h"
#include "plan/belief.h"
#include "plan/experiment/loop.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/experiment/strategy_rules.h"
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
// the folder; the session reads its features, labels and attributes. `wide`: with push and
// press too, so that more than one behavior is legal in some x.
void MakeDatasetFolder(const fs::path& work, bool wide = false) {
  synth::GeneratorOptions generator;
  generator.out_dir = work / "rec";
  generator.num_objects = 20;
  generator.num_trials = 1;
  generator.seed = 5;
  generator.behaviors = {synth::Behavior::kLook, synth::Behavior::kGrasp, synth::Behavior::kLift,
                         synth::Behavior::kShake};
  if (wide)
    generator.behaviors.insert(generator.behaviors.end(),
                               {synth::Behavior::kPush, synth::Behavior::kPress});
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
  if (wide) extract.behaviors.insert(extract.behaviors.end(), {"push", "press"});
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
  // itrs-calibrated, kept as the test reads the loop's rule: the labels of the last
  // retraining, (object, slot) queried before it and since, the trials fitted on, the fit.
  std::map<std::string, std::vector<std::int8_t>> trained;
  std::set<std::pair<std::string, int>> earlier, batch;
  std::vector<plan::LabeledTrial> fit_trials;
  learn::ObservationModel planning;  // the tempered Theta
  double reliability = 1;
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
  // itrs-calibrated: the batch's queries become earlier ones; the labels the new classifiers
  // were trained on; the reliability fitted on the first encounters, Theta tempered by it.
  e->earlier.insert(e->batch.begin(), e->batch.end());
  e->batch.clear();
  e->trained.clear();
  for (const auto& data : e->dataset.behaviors) {
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      auto& labels = e->trained.try_emplace(data.object[i], kAttributes.size(), -1).first->second;
      for (std::size_t s = 0; s < kAttributes.size(); ++s) {
        if (data.labels[e->indices[s]][i] >= 0) labels[s] = data.labels[e->indices[s]][i];
      }
    }
  }
  const plan::CalibratedTheta calibrated =
      plan::CalibrateTheta(e->theta, e->fit_trials, plan::LoopOptions::Calibrated{}, e->trained,
                           kAttributes, e->behaviors);
  e->planning = calibrated.theta;
  e->reliability = calibrated.reliability;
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
    // One folder per test: ctest runs them side by side.
    work_ = testing::ScratchDir(std::string("session_choice_") +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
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
    LoadExpected();
  }

  void LoadExpected() {
    e_ = Expected{};
    e_.dataset =
        learn::LoadDataset(options_.dataset_dir / "features", options_.dataset_dir / "labels.csv");
    for (const auto& a : kAttributes) e_.indices.push_back(e_.dataset.AttributeIndex(a));
    for (const auto& data : e_.dataset.behaviors) e_.behaviors.push_back(data.behavior);
  }

  // The dataset folder with push and press as well (MakeDatasetFolder()'s `wide`).
  void UseWideDataset() {
    MakeDatasetFolder(work_ / "wide", true);
    options_.dataset_dir = work_ / "wide" / "ds";
    LoadExpected();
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
    const bool calibrated = options_.loop.strategy == plan::Strategy::kItrsCalibrated;
    plan::OnralModelOptions model;
    for (int s : slots) model.attributes.push_back(kAttributes[s]);
    model.behaviors = e_.behaviors;
    model.costs = options_.loop.costs;
    model.itrs = options_.loop.itrs;
    model.itrs.delta = e_.delta;
    model.bounded_shaping = calibrated;  // always on for itrs-calibrated
    const plan::Pomdp pomdp = plan::BuildOnralModel(calibrated ? e_.planning : e_.theta, model);
    const plan::AlphaVectors policy = plan::SolvePomdp(pomdp, options_.loop.solver).policy;
    const int n = static_cast<int>(slots.size());
    const double max_seconds = 4 * (n == 1 ? 50.0 : 80.0);  // the loop's default budget
    json request = {{"cmd", "query"}, {"object", object}, {"attributes", json::array()}};
    for (int s : slots) request["attributes"].push_back(kAttributes[s]);
    json reply = json::parse(session->Handle(request.dump()));
    {
      // The policy the session solved (its cache file) is the test's own, value for value.
      const json status = json::parse(session->Handle(R"({"cmd":"status"})"));
      std::string name;
      for (int s : slots) name += (name.empty() ? "" : "+") + kAttributes[s];
      const plan::AlphaVectors solved = plan::ReadAlphaFile(
          options_.state_dir / ("gen_" + std::to_string(status["generation"].get<int>())) /
          "policies" / (name + ".alpha"));
      EXPECT_EQ(solved.vectors.size(), policy.vectors.size()) << object;
      for (std::size_t k = 0; k < std::min(solved.vectors.size(), policy.vectors.size()); ++k) {
        EXPECT_EQ(solved.vectors[k].action, policy.vectors[k].action) << object << " vector " << k;
        for (std::size_t v = 0; v < policy.vectors[k].values.size(); ++v) {
          EXPECT_NEAR(solved.vectors[k].values[v], policy.vectors[k].values[v], 1e-6)
              << object << " vector " << k;
        }
      }
    }
    std::vector<double> belief = pomdp.initial_belief();
    int state = 0, steps = 0;
    double cost = 0;
    struct Sensed {
      int behavior;
      TrialKey key;
      std::vector<std::vector<double>> rows;
    };
    std::vector<Sensed> sensed;
    std::vector<std::pair<int, int>> observed;  // (behavior, z) of each sensed step
    while (true) {
      plan::LoopStep next = plan::ChooseLoopStep(pomdp, policy, belief, state, steps, cost,
                                                 options_.loop.max_steps, max_seconds);
      if (next.action < 0 && calibrated) {
        // A tie of the belief answered with the base rates of the labels trained on.
        const std::vector<double> y = plan::MarginalY(belief, n);
        const double top = y[next.answer];
        std::vector<double> rates = plan::BaseRates(e_.trained, slots);
        int best = next.answer;
        for (int v = 0; v < static_cast<int>(y.size()); ++v) {
          if (std::abs(y[v] - top) <= 1e-9 * top && rates[v] > rates[best]) best = v;
        }
        next.answer = best;
      }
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
        if (calibrated) {
          // Fitted on only if the classifiers had no label of the object for the query and no
          // earlier batch queried it for these attributes.
          const auto known = e_.trained.find(object);
          bool first = true;
          for (int s : slots) {
            if (known != e_.trained.end() && known->second[s] >= 0) first = false;
            if (e_.earlier.count({object, s})) first = false;
          }
          if (first) e_.fit_trials.push_back({slots, observed, next.answer, truth == next.answer});
          for (int s : slots) e_.batch.insert({object, s});
        }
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
        observed.push_back({action, observation});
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

  // The truth of the robot's 40 objects, from the generator's labels.csv.
  void LoadTruth() {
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

  // One N = 1 query of a random strategy followed to its answer, each action checked legal in
  // the test's own x and within the loop's budget, the answer the most likely y of the test's
  // own belief (gen 0's Theta: `theta`; unchecked without `check_answer`), then labeled.
  // `restart_at`: the step after which the session is closed and opened again (its next action
  // must not change). Returns the actions.
  std::vector<std::string> FollowRandomQuery(std::unique_ptr<Session>* session,
                                             const std::string& object, int slot, int trial_base,
                                             int restart_at = -1, bool check_answer = true) {
    plan::OnralModelOptions model;
    model.attributes = {kAttributes[slot]};
    model.behaviors = e_.behaviors;
    model.costs = options_.loop.costs;
    const plan::Pomdp pomdp = plan::BuildOnralModel(e_.theta, model);
    json reply = json::parse((*session)->Handle(
        json{{"cmd", "query"}, {"object", object}, {"attributes", {kAttributes[slot]}}}.dump()));
    std::vector<double> belief = pomdp.initial_belief();
    std::vector<std::string> actions;
    int state = 0;
    double cost = 0;
    while (reply.contains("action")) {
      const std::string name = reply["action"].get<std::string>();
      const int action = static_cast<int>(
          std::find(e_.behaviors.begin(), e_.behaviors.end(), name) - e_.behaviors.begin());
      EXPECT_TRUE(pomdp.legal(state, action)) << object << ": " << name << " in x " << state;
      cost += Cost(action);
      EXPECT_LE(cost, 50.0) << object << ": past the budget";
      actions.push_back(name);
      if (static_cast<int>(actions.size()) - 1 == restart_at) {
        session->reset();
        *session = Session::Open(options_);
        const json status = json::parse((*session)->Handle(R"({"cmd":"status"})"));
        EXPECT_EQ(status["pending"]["action"], name) << "a restart changed the next action";
      }
      const fs::path dir = synth::GenerateTrial(robot_, object, synth::BehaviorFromString(name),
                                                trial_base + static_cast<int>(actions.size()));
      reply = json::parse(
          (*session)->Handle(json{{"cmd", "observed"}, {"trial_dir", dir.string()}}.dump()));
      const json status = json::parse((*session)->Handle(R"({"cmd":"status"})"));
      const std::string z =
          reply.contains("action")
              ? status["pending"]["steps"].back()["observation"].get<std::string>()
              : reply["steps"].back()["observation"].get<std::string>();
      const int observation = z == "none" ? 2 : (z == "z_1" ? 1 : 0);
      state = plan::LoopSuccessorState(pomdp, action, state);
      if (plan::ObservationProbability(pomdp, belief, action, observation) > 0)
        belief = plan::UpdateBelief(pomdp, belief, action, observation);
    }
    const std::vector<double> y = plan::MarginalY(belief, 1);
    EXPECT_TRUE(reply["forced"].get<bool>()) << reply.dump();
    if (check_answer) {
      EXPECT_EQ(reply["answer"][kAttributes[slot]].get<bool>(), y[1] > y[0]) << reply.dump();
      EXPECT_NEAR(reply["belief"][kAttributes[slot]].get<double>(), y[1], 1e-9);
    }
    last_label_ = json::parse((*session)->Handle(
        json{{"cmd", "label"}, {"values", {{kAttributes[slot], Label(object, kAttributes[slot])}}}}
            .dump()));
    EXPECT_FALSE(last_label_.contains("error")) << last_label_.dump();
    return actions;
  }

  fs::path work_;
  SessionOptions options_;
  synth::GeneratorOptions robot_;
  learn::LearnOptions learn_;
  Expected e_;
  std::map<std::string, std::map<std::string, bool>> labels_;
  int observations_ = 0;
  json last_label_;  // FollowRandomQuery()'s label reply
};

TEST_F(SessionChoiceTest, ActionsObservationsAndAnswersAreTheLoops) {
  LoadTruth();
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
  // At this reliability, on new objects, N = 1 and N = 2.
  const std::vector<std::vector<int>> last = {{0}, {1}, {2}, {0, 1}, {1, 2}, {0, 2}};
  for (std::size_t q = 0; q < last.size(); ++q) {
    FollowQuery(session.get(), synth::ObjectName(36 + static_cast<int>(q % 4)), last[q], -1,
                3000 + 60 * static_cast<int>(q), &after);
  }
  std::printf("session_choice_test: %d actions and %d observations compared\n", actions,
              observations_);
}

TEST_F(SessionChoiceTest, CalibratedFitsAndPlansAsTheLoop) {
  LoadTruth();
  options_.loop.strategy = plan::Strategy::kItrsCalibrated;
  // A shaping that can exceed an action's cost, so that its bound changes the rewards.
  options_.loop.itrs.alpha = 4;
  options_.loop.itrs.beta = 0;
  // A teacher that contradicts the classifiers on some objects: the fitted reliability falls
  // below 1, and the tempered Theta is what the session must plan with.
  for (int k = 21; k <= 22; ++k) {
    for (auto& [attribute, value] : labels_[synth::ObjectName(k)]) value = !value;
  }
  auto session = Session::Open(options_);
  Retrain({0, 1, 2}, learn_, &e_);
  ExpectSameTheta(e_.planning, options_.state_dir / "gen_0" / "planning_model.csv");
  std::set<int> changed;
  // Batch 1: new objects, one of them twice (both are first encounters: no earlier batch), and
  // an N = 2 query on a contradicted object (a wrong answer labels nothing).
  for (int q = 0; q < 8; ++q) {
    const std::string object = synth::ObjectName(21 + (q == 7 ? 0 : q));
    FollowQuery(session.get(), object, {q % 3}, q == 3 ? 0 : -1, 1000 + 60 * q, &changed);
  }
  FollowQuery(session.get(), synth::ObjectName(22), {0, 2}, -1, 1500, &changed);
  const std::size_t first_batch = e_.fit_trials.size();
  EXPECT_EQ(first_batch, 9u);
  json retrained = json::parse(session->Handle(R"({"cmd":"retrain"})"));
  Retrain(changed, learn_, &e_);
  EXPECT_EQ(retrained["retrained"]["reliability_trials"].get<std::size_t>(), first_batch);
  EXPECT_DOUBLE_EQ(retrained["retrained"]["reliability"].get<double>(), e_.reliability);
  ExpectSameTheta(e_.theta, options_.state_dir / "gen_1" / "observation_model.csv");
  ExpectSameTheta(e_.planning, options_.state_dir / "gen_1" / "planning_model.csv");
  // Batch 2: objects queried before for the same attributes (labeled for them, or answered
  // wrong and not) are not fitted on; new objects are, taught wrong so the fit falls further.
  for (int k = 33; k <= 35; ++k) {
    for (auto& [attribute, value] : labels_[synth::ObjectName(k)]) value = !value;
  }
  std::set<int> after;
  for (int q = 0; q < 6; ++q) {
    const std::string object = synth::ObjectName(q < 3 ? 21 + q : 30 + q);
    FollowQuery(session.get(), object, {q % 3}, -1, 2000 + 60 * q, &after);
  }
  FollowQuery(session.get(), synth::ObjectName(22), {0, 2}, -1, 2500, &after);
  EXPECT_EQ(e_.fit_trials.size(), first_batch + 3) << "objects 21-23 were queried before";
  // A restarted session keeps the fit and its bookkeeping.
  session.reset();
  session = Session::Open(options_);
  retrained = json::parse(session->Handle(R"({"cmd":"retrain"})"));
  Retrain(after, learn_, &e_);
  EXPECT_EQ(retrained["retrained"]["reliability_trials"].get<std::size_t>(), e_.fit_trials.size());
  EXPECT_DOUBLE_EQ(retrained["retrained"]["reliability"].get<double>(), e_.reliability);
  ExpectSameTheta(e_.planning, options_.state_dir / "gen_2" / "planning_model.csv");
  const json status = json::parse(session->Handle(R"({"cmd":"status"})"));
  EXPECT_EQ(status["strategy"], "itrs-calibrated");
  EXPECT_DOUBLE_EQ(status["reliability"].get<double>(), e_.reliability);
  FollowQuery(session.get(), synth::ObjectName(38), {1}, -1, 3000, &after);
  std::printf("session_choice_test: reliability %.2f over %zu trials\n", e_.reliability,
              e_.fit_trials.size());
}

TEST_F(SessionChoiceTest, CalibratedTiesAreAnsweredWithTheTrainedBaseRates) {
  LoadTruth();
  options_.loop.strategy = plan::Strategy::kItrsCalibrated;
  // A teacher that contradicts every answer: the reliability falls to its floor, no action is
  // then worth its cost, and each query reports at its uniform prior, a tie of every y.
  for (int k = 21; k <= 28; ++k) {
    for (auto& [attribute, value] : labels_[synth::ObjectName(k)]) value = !value;
  }
  auto session = Session::Open(options_);
  Retrain({0, 1, 2}, learn_, &e_);
  std::set<int> changed;
  for (int q = 0; q < 8; ++q)
    FollowQuery(session.get(), synth::ObjectName(21 + q), {q % 3}, -1, 1000 + 60 * q, &changed);
  session->Handle(R"({"cmd":"retrain"})");
  Retrain(changed, learn_, &e_);
  // FollowQuery() answers a tie with the base rates of the labels trained on, as the loop does.
  int at_prior = 0;
  const std::vector<std::vector<int>> queries = {{0}, {1}, {2}, {0, 1}, {0, 2}, {1, 2}};
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const std::string object = synth::ObjectName(30 + static_cast<int>(q));
    at_prior += FollowQuery(session.get(), object, queries[q], -1, 2000 + 60 * static_cast<int>(q),
                            &changed) == 0;
  }
  std::printf("session_choice_test: reliability %.2f, %d of %zu queries answered at the prior\n",
              e_.reliability, at_prior, queries.size());
  EXPECT_LE(e_.reliability, 0.1);
  EXPECT_GT(at_prior, 0) << "no query reported at its prior: no tie was tested";
}

TEST_F(SessionChoiceTest, RandomLegalDrawsLegalActionsWithinTheBudgetAlikeAfterARestart) {
  LoadTruth();
  options_.loop.strategy = plan::Strategy::kRandomLegal;
  UseWideDataset();
  auto session = Session::Open(options_);
  Retrain({0, 1, 2}, learn_, &e_);
  std::size_t actions = 0;
  std::set<std::string> distinct;
  for (int q = 0; q < 5; ++q) {
    const auto taken = FollowRandomQuery(&session, synth::ObjectName(21 + q), q % 3, 1000 + 60 * q,
                                         q == 2 ? 1 : -1);
    actions += taken.size();
    distinct.insert(taken.begin(), taken.end());
    EXPECT_TRUE(last_label_["learned"].get<bool>());
    EXPECT_EQ(last_label_["added"].get<std::size_t>(), taken.size());
  }
  EXPECT_GT(distinct.size(), 1u) << "every draw picked the same behavior";
  EXPECT_GE(actions, 5u);
  // The same seed on a fresh state draws the same actions; another seed other ones.
  const auto replay = [&](std::uint64_t seed, const std::string& name) {
    options_.loop.seed = seed;
    options_.state_dir = work_ / name;
    auto other = Session::Open(options_);
    std::vector<std::string> all;
    for (int q = 0; q < 5; ++q) {
      // Another seed deals other folds, so gen 0's Theta differs from the test's.
      const auto taken =
          FollowRandomQuery(&other, synth::ObjectName(21 + q), q % 3, 1000 + 60 * q, -1, seed == 1);
      all.insert(all.end(), taken.begin(), taken.end());
    }
    return all;
  };
  const std::vector<std::string> same = replay(1, "state_seed1");
  EXPECT_EQ(same.size(), actions);
  EXPECT_NE(replay(2, "state_seed2"), same);
  const json retrained = json::parse(session->Handle(R"({"cmd":"retrain"})"));
  EXPECT_FALSE(retrained["retrained"]["retrained"].empty()) << retrained.dump();
}

TEST_F(SessionChoiceTest, RandomLegalOfflineLearnsNothing) {
  LoadTruth();
  options_.loop.strategy = plan::Strategy::kRandomLegalOffline;
  auto session = Session::Open(options_);
  Retrain({0, 1, 2}, learn_, &e_);
  for (int q = 0; q < 3; ++q) {
    const auto taken = FollowRandomQuery(&session, synth::ObjectName(21 + q), q, 1000 + 60 * q);
    EXPECT_FALSE(taken.empty());
    EXPECT_FALSE(last_label_["learned"].get<bool>()) << last_label_.dump();
    EXPECT_EQ(last_label_["added"].get<int>(), 0);
  }
  const json retrained = json::parse(session->Handle(R"({"cmd":"retrain"})"));
  EXPECT_TRUE(retrained["retrained"]["retrained"].empty()) << retrained.dump();
  ExpectSameTheta(e_.theta, options_.state_dir / "gen_1" / "observation_model.csv");
  const json status = json::parse(session->Handle(R"({"cmd":"status"})"));
  EXPECT_EQ(status["instances_added"].get<int>(), 0);
  EXPECT_EQ(status["labeled"].get<int>(), 3);
  // The state is bound to its strategy.
  session.reset();
  options_.loop.strategy = plan::Strategy::kRandomLegal;
  try {
    Session::Open(options_);
    ADD_FAILURE() << "a state started offline opened with random-legal";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--config: strategy 'random-legal'"), std::string::npos)
        << e.what();
  }
}

TEST_F(SessionChoiceTest, ATamperedStateIsRefusedNamingTheField) {
  LoadTruth();
  {
    auto session = Session::Open(options_);
    // The first attribute whose policy acts (one may report at once).
    json query;
    for (const auto& attribute : kAttributes) {
      query = json::parse(session->Handle(
          json{{"cmd", "query"}, {"object", "obj_021"}, {"attributes", {attribute}}}.dump()));
      if (query.contains("action")) break;
      session->Handle(R"({"cmd":"cancel"})");
    }
    ASSERT_TRUE(query.contains("action")) << query.dump();
    ASSERT_FALSE(json::parse(session->Handle(R"({"cmd":"failed"})")).contains("error"));
  }
  const json good = json::parse(ReadFile(options_.state_dir / "session.json"));
  ASSERT_FALSE(good["pending"]["steps"].empty());
  const std::vector<std::pair<std::function<void(json*)>, std::string>> cases = {
      {[](json* j) { (*j)["pending"]["slots"] = {7}; }, "pending.slots: attribute slot 7"},
      {[](json* j) {
         (*j)["pending"]["slots"] = {2, 0};
       },
       "pending.slots: not ascending"},
      {[](json* j) { (*j)["pending"]["belief"] = {1.0}; }, "pending.belief has 1 values"},
      {[](json* j) { (*j)["pending"]["belief"][0] = -3.0; }, "pending.belief holds a value"},
      {[](json* j) { (*j)["pending"]["next_action"] = 99; }, "pending.next_action"},
      {[](json* j) { (*j)["pending"]["state"] = 100000; }, "pending.state"},
      {[](json* j) { (*j)["pending"]["steps"][0]["action"] = "fly"; }, "'fly' is not a behavior"},
      {[](json* j) { (*j)["changed"] = {42}; }, "changed: attribute slot 42"},
      {[](json* j) { (*j)["num_correct"] = 5; }, "the counts"},
      {[](json* j) {
         (*j)["calibration"]["fit_trials"] = {
             {{"query", {0}}, {"observations", {{99, 1}}}, {"answer", 0}, {"correct", true}}};
       },
       "calibration.fit_trials: an observation out of range"},
      {[](json* j) {
         (*j)["calibration"]["trained_labels"] = {{"obj_001", {1}}};
       },
       "obj_001 has 1 labels"},
      {[](json* j) { (*j)["calibration"]["reliability"] = 2; }, "calibration.reliability"},
      {[](json* j) { (*j)["generation"] = 1e30; }, "generation: not an integer"},
      {[](json* j) { (*j)["pending"]["slots"] = {4e29}; }, "pending.slots: not an integer"},
      {[](json* j) { (*j)["num_queries"] = 99999999999; }, "num_queries: 99999999999 is not in"},
      {[](json* j) {
         (*j)["calibration"]["trained_labels"] = {{"obj_001", {1, 0, 7}}};
       },
       "calibration.trained_labels: 7 is not in [-1, 1]"},
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const fs::path dir = work_ / ("tampered_" + std::to_string(c));
    fs::remove_all(dir);
    fs::copy(options_.state_dir, dir, fs::copy_options::recursive);
    json state = good;
    cases[c].first(&state);
    WriteFileAtomically(dir / "session.json", state.dump() + "\n");
    SessionOptions options = options_;
    options.state_dir = dir;
    try {
      Session::Open(options);
      ADD_FAILURE() << "case " << c << " (" << cases[c].second << "): opened";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("session.json: "), std::string::npos) << what;
      EXPECT_NE(what.find(cases[c].second), std::string::npos) << what;
    }
  }
  // The untouched state still opens and goes on.
  auto session = Session::Open(options_);
  EXPECT_FALSE(json::parse(session->Handle(R"({"cmd":"status"})")).contains("error"));
}

}  // namespace
}  // namespace onral::session
