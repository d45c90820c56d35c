#include "session/session.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common/csv.h"
#include "learn/observation_model.h"
#include "plan/experiment/strategy_rules.h"
#include "plan/onral_model.h"
#include "session/generation.h"
#include "session/labelling.h"
#include "session/live_dataset.h"
#include "session/query_steps.h"
#include "session/requests.h"
#include "session/retraining.h"
#include "session/session_state.h"
#include "session/state_store.h"

namespace onral::session {
namespace fs = std::filesystem;
using nlohmann::json;

void SessionOptions::Validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("SessionOptions::" + what);
  };
  if (state_dir.empty()) fail("state_dir must not be empty");
  if (dataset_dir.empty()) fail("dataset_dir must not be empty");
  if (batch < 0) fail("batch must be >= 0");
  if (num_threads < 1) fail("num_threads must be >= 1");
  loop.Validate();
}

namespace {

// The options checked, with the loop's strategy-dependent setting (ApplyRunDefaults()).
SessionOptions Resolved(SessionOptions options) {
  options.Validate();
  if (options.loop.strategy == plan::Strategy::kItrsCalibrated) options.loop.bounded_shaping = true;
  return options;
}

bool IsCalibrated(const plan::LoopOptions& loop) {
  return loop.strategy == plan::Strategy::kItrsCalibrated;
}

}  // namespace

// The session's request handlers over its parts: the state folder (store_), the instances
// (dataset_), the loaded generation (generation_) and session.json's content (state_).
class Session::Impl {
 public:
  // Members are built in order: options checked, the state folder locked, the dataset loaded;
  // then the state is resumed or started.
  explicit Impl(const SessionOptions& options)
      : options_(Resolved(options)),
        store_(options_.state_dir),
        dataset_(options_.dataset_dir, options_.loop.costs) {
    if (store_.HasState()) {
      state_ = store_.Load(dataset_.attributes().size(), dataset_.behaviors().size());
      if (state_.dataset_dir != fs::absolute(options_.dataset_dir).lexically_normal().string()) {
        throw InputError("--dataset-dir " + options_.dataset_dir.string() + ": the state in " +
                         options_.state_dir.string() + " was started on " + state_.dataset_dir);
      }
      const std::string strategy = plan::StrategyName(options_.loop.strategy);
      if (!state_.strategy.empty() && state_.strategy != strategy) {
        throw InputError("--config: strategy '" + strategy + "', but the state in " +
                         options_.state_dir.string() + " was started with '" + state_.strategy +
                         "' (start a new --state)");
      }
      store_.ReplayJournal(state_.journal_bytes, state_.num_instances, [this](const json& record) {
        dataset_.Apply(record, store_.JournalPath());
      });
    } else {
      Initialise();
    }
    store_.RemoveOtherGenerations(state_.generation);
    LoadGeneration();
    CheckPendingQuery();
    costs_ = plan::BehaviorCosts(options_.loop.costs, dataset_.behaviors());
  }

  std::string Handle(const std::string& line) {
    const SessionState saved = state_;
    try {
      const json request = ParseRequest(line);
      return Dispatch(request["cmd"].get<std::string>(), request).dump();
    } catch (const RequestError& e) {
      state_ = saved;
      return json{{"error", e.what()}}.dump();
    }
  }

 private:
  json Dispatch(const std::string& cmd, const json& request) {
    if (cmd == "query") return Query(request);
    if (cmd == "observed") return Observed(request, false);
    if (cmd == "failed") return Observed(request, true);
    if (cmd == "label") return Label(request);
    if (cmd == "retrain") {
      CheckFields(request, {"cmd"});
      if (state_.pending)
        throw RequestError("retrain: a query is pending; finish it (and label it) first");
      json reply = {{"retrained", Retrain()}};
      store_.Commit(state_);
      return reply;
    }
    if (cmd == "cancel") {
      CheckFields(request, {"cmd"});
      if (!state_.pending) throw RequestError("cancel: no query is pending");
      json reply = {{"cancelled", state_.pending->object}, {"steps", state_.pending->steps.size()}};
      state_.pending.reset();
      store_.Commit(state_);
      return reply;
    }
    if (cmd == "status") {
      CheckFields(request, {"cmd"});
      return Status();
    }
    throw RequestError("field 'cmd': unknown command '" + cmd +
                       "' (query, observed, failed, label, cancel, retrain, status)");
  }

  // First use: generation 0 is trained as the loop trains after pretraining (every attribute,
  // on the dataset folder's instances), so every generation's Theta is the loop's for its data.
  void Initialise() {
    state_ = SessionState{};
    state_.dataset_dir = fs::absolute(options_.dataset_dir).lexically_normal().string();
    state_.strategy = plan::StrategyName(options_.loop.strategy);
    fs::remove_all(store_.GenerationDir(0));
    for (int slot = 0; slot < static_cast<int>(dataset_.attributes().size()); ++slot)
      state_.changed.insert(slot);
    Retrain(false);
    store_.StartJournal();
    store_.Commit(state_);
  }

  // The pending query's belief, x and steps against its model (session.json's other fields are
  // checked as it is read).
  void CheckPendingQuery() {
    if (!state_.pending) return;
    const PendingQuery& p = *state_.pending;
    const plan::Pomdp& pomdp = *Policy(p.slots).pomdp;
    const auto fail = [&](const std::string& what) {
      throw InputError((options_.state_dir / "session.json").string() + ": pending." + what);
    };
    if (p.belief.size() != static_cast<std::size_t>(pomdp.num_states()))
      fail("belief has " + std::to_string(p.belief.size()) + " values, the query's model " +
           std::to_string(pomdp.num_states()) + " states");
    double sum = 0;
    for (double b : p.belief) {
      if (!(b >= 0 && b <= 1)) fail("belief holds a value outside [0, 1]");
      sum += b;
    }
    if (std::abs(sum - 1) > 1e-6) fail("belief does not sum to 1");
    if (p.state >= pomdp.num_states()) fail("state is not one of the model's");
    for (const Step& step : p.steps) {
      const auto& names = dataset_.behaviors();
      if (std::find(names.begin(), names.end(), step.action) == names.end())
        fail("steps: '" + step.action + "' is not a behavior of the dataset");
    }
  }

  void LoadGeneration() {
    generation_.Load(store_.GenerationDir(state_.generation), dataset_.attributes(),
                     dataset_.behaviors());
  }

  const QueryPolicy& Policy(const std::vector<int>& slots) {
    const std::vector<double> prior =
        IsCalibrated(options_.loop)
            ? plan::CalibratedPrior(options_.loop.calibrated, state_.trained_labels, slots)
            : std::vector<double>{};
    return generation_.Policy(slots, options_.loop, state_.delta, prior);
  }

  void NextStep(const QueryPolicy& query, PendingQuery* p) const {
    ChooseNextStep(query, options_.loop, costs_, state_.trained_labels, p);
  }

  json Reply(const PendingQuery& pending) const {
    return StepReply(pending, dataset_.attributes(), dataset_.behaviors());
  }

  json Query(const json& request) {
    CheckFields(request, {"cmd", "object", "attributes"});
    if (state_.pending) {
      throw RequestError(
          std::string("query: the query on ") + state_.pending->object + " is pending (" +
          (state_.pending->next_action >= 0 ? "awaiting observed or failed" : "awaiting label") +
          ")");
    }
    PendingQuery p;
    p.index = state_.num_queries;
    p.object = QueryObject(request);
    p.slots = QuerySlots(request, dataset_.attributes());
    p.belief = Policy(p.slots).pomdp->initial_belief();
    NextStep(Policy(p.slots), &p);
    state_.pending = std::move(p);
    ++state_.num_queries;
    store_.Commit(state_);
    return Reply(*state_.pending);
  }

  json Observed(const json& request, bool failed) {
    const std::string cmd = failed ? "failed" : "observed";
    CheckFields(request,
                failed ? std::set<std::string>{"cmd"} : std::set<std::string>{"cmd", "trial_dir"});
    if (!state_.pending) throw RequestError(cmd + ": no query is pending (send query first)");
    PendingQuery p = *state_.pending;
    if (p.next_action < 0)
      throw RequestError(cmd + ": the query on " + p.object + " is answered; send label");
    const int action = p.next_action;
    Step step;
    step.action = dataset_.behaviors()[action];
    const QueryPolicy& query = Policy(p.slots);
    int observation = 1 << p.slots.size();  // none
    if (!failed) {
      const fs::path dir = ObservedTrialDir(request, options_.recordings_dir);
      std::vector<const learn::FusedClassifier*> classifiers;
      for (int a : p.slots) classifiers.push_back(generation_.classifier(a, action));
      observation = SenseTrial(dir, p.object, dataset_.recorded(action), classifiers,
                               store_.ExtractDir(), options_.num_threads, &step);
    }
    RecordStep(query, costs_[action], observation, std::move(step), &p);
    NextStep(query, &p);
    state_.pending = std::move(p);
    store_.Commit(state_);
    return Reply(*state_.pending);
  }

  json Label(const json& request) {
    CheckFields(request, {"cmd", "values"});
    if (!state_.pending || state_.pending->next_action >= 0) {
      throw RequestError(state_.pending
                             ? "label: the query on " + state_.pending->object +
                                   " awaits observed or failed"
                             : "label: no query is awaiting its label (send query first)");
    }
    const PendingQuery p = *state_.pending;
    const int truth = LabelTruth(request, p.slots, dataset_.attributes());
    LabelOutcome outcome = LabelQuery(p, truth, dataset_.attributes(), options_.always_learn);
    if (options_.loop.strategy == plan::Strategy::kRandomLegalOffline) {
      // Frozen perception: what the query sensed is not kept.
      outcome.records.clear();
      outcome.learned.clear();
      outcome.labels = json::object();
    }
    if (IsCalibrated(options_.loop)) {
      // As the loop's training trials: the fit reads first encounters (FirstEncounter()).
      if (!options_.loop.calibrated.fit_on_unseen_objects ||
          plan::FirstEncounter(state_.trained_labels, state_.earlier_queries, p.object, p.slots)) {
        state_.fit_trials.push_back(
            {p.slots, SensedObservations(p, dataset_.behaviors()), p.answer, outcome.correct});
      }
      for (int a : p.slots) state_.batch_queries.insert({p.object, a});
    }
    // Journal first, then session.json: a kill in between leaves lines the next start cuts off.
    std::string lines;
    for (const json& record : outcome.records) {
      lines += record.dump() + "\n";
      dataset_.Apply(record, store_.JournalPath());
      state_.changed.insert(outcome.learned.begin(), outcome.learned.end());
    }
    store_.AppendToJournal(lines);
    state_.journal_bytes += lines.size();
    state_.num_instances += outcome.records.size();
    state_.pending.reset();
    ++state_.num_labeled;
    state_.num_correct += outcome.correct;
    ++state_.labeled_since_retrain;
    json retrained = nullptr;
    if (state_.labeled_since_retrain >= RetrainBatch(options_.batch, options_.loop, p.slots.size()))
      retrained = Retrain();
    store_.Commit(state_);
    return {{"correct", outcome.correct},
            {"added", outcome.records.size()},
            {"learned", !outcome.labels.empty()},
            {"retrained", retrained},
            {"theta", generation_.ThetaOf(p.slots)}};
  }

  // The loop's retraining: the attributes whose labeled data changed since the last one are
  // cross-validated and trained (the others keep theirs), Theta rebuilt; a new generation,
  // named in session.json last. `next`: false for generation 0 (no previous one).
  json Retrain(bool next = true) {
    const int generation = state_.generation + (next ? 1 : 0);
    const fs::path previous = next ? store_.GenerationDir(state_.generation) : fs::path();
    fs::remove_all(store_.GenerationDir(generation));
    const GenerationUpdate update =
        WriteGeneration(dataset_.dataset(), dataset_.attributes(), dataset_.attribute_indices(),
                        state_.changed, RetrainOptions(options_.loop, options_.num_threads),
                        previous, store_.GenerationDir(generation));
    if (IsCalibrated(options_.loop)) Calibrate(update.theta, store_.GenerationDir(generation));
    state_.generation = generation;
    state_.delta = options_.loop.auto_delta ? dataset_.AutoDelta() : options_.loop.itrs.delta;
    state_.labeled_since_retrain = 0;
    state_.changed.clear();
    state_.last_retrain = {{"generation", state_.generation},
                           {"instances", state_.num_instances},
                           {"retrained", update.retrained},
                           {"kept", update.kept}};
    if (IsCalibrated(options_.loop)) {
      state_.last_retrain["reliability"] = state_.reliability;
      state_.last_retrain["reliability_trials"] = state_.fit_trials.size();
    }
    LoadGeneration();
    return state_.last_retrain;
  }

  // kItrsCalibrated after a retraining, as the loop's UpdateTheta(): the queries since the last
  // one become earlier ones, the trained labels are the data's now, and the planner's Theta
  // (written to `dir`'s planning_model.csv) is `theta` tempered by the reliability fitted on
  // the labeled first encounters.
  void Calibrate(const learn::ObservationModel& theta, const fs::path& dir) {
    state_.earlier_queries.insert(state_.batch_queries.begin(), state_.batch_queries.end());
    state_.batch_queries.clear();
    state_.trained_labels = plan::LabeledObjects(dataset_.dataset(), dataset_.attribute_indices());
    const plan::CalibratedTheta calibrated =
        plan::CalibrateTheta(theta, state_.fit_trials, options_.loop.calibrated,
                             state_.trained_labels, dataset_.attributes(), dataset_.behaviors());
    learn::WriteObservationModel(dir / kPlanningModelFile, calibrated.theta);
    state_.reliability = calibrated.reliability;
  }

  json Status() const {
    json j = {{"strategy", plan::StrategyName(options_.loop.strategy)},
              {"generation", state_.generation},
              {"instances_added", state_.num_instances},
              {"queries", state_.num_queries},
              {"labeled", state_.num_labeled},
              {"correct", state_.num_correct},
              {"labeled_since_retrain", state_.labeled_since_retrain},
              {"delta", state_.delta},
              {"attributes", dataset_.attributes()},
              {"behaviors", dataset_.behaviors()},
              {"last_retrain", state_.last_retrain},
              {"pending", nullptr}};
    if (IsCalibrated(options_.loop)) j["reliability"] = state_.reliability;
    if (state_.pending) {
      const PendingQuery& p = *state_.pending;
      json attributes = json::array(), steps = json::array();
      for (int a : p.slots) attributes.push_back(dataset_.attributes()[a]);
      for (const auto& s : p.steps)
        steps.push_back({{"action", s.action}, {"observation", s.observation}});
      j["pending"] = {{"object", p.object},
                      {"attributes", attributes},
                      {"waiting_for", p.next_action >= 0 ? "observed" : "label"},
                      {"steps", steps}};
      if (p.next_action >= 0)
        j["pending"]["action"] = dataset_.behaviors()[p.next_action];
      else
        j["pending"]["answer"] = Reply(p)["answer"];
    }
    return j;
  }

  const SessionOptions options_;
  StateStore store_;     // holds the lock for as long as the session lives
  LiveDataset dataset_;  // the dataset folder's instances, then the session's
  Generation generation_;
  SessionState state_;
  std::vector<double> costs_;  // seconds per POMDP behavior
};

Session::Session(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Session::~Session() = default;

std::unique_ptr<Session> Session::Open(const SessionOptions& options) {
  return std::unique_ptr<Session>(new Session(std::make_unique<Impl>(options)));
}

std::string Session::Handle(const std::string& request) { return impl_->Handle(request); }

}  // namespace onral::session
