#include "session/session.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <tuple>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/json_strict.h"
#include "learn/artefacts.h"
#include "learn/learn_cache.h"
#include "learn/models.h"
#include "plan/alpha_vectors.h"
#include "plan/belief.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/onral_model.h"
#include "session/retraining.h"
#include "session/trial_features.h"

namespace onral::session {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char kFormat[] = "onral-session 1";

// A request the session refuses: the reply is {"error": what}, nothing changes.
class RequestError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One performed action of the pending query; `rows` are what it sensed (none: failed).
struct Step {
  std::string action, observation;
  std::string trial_dir;
  TrialKey key;
  bool sensed = false;
  std::vector<std::vector<double>> rows;  // per modality of the behavior, empty: absent
};

struct Pending {
  std::string object;
  std::vector<int> slots;  // attribute slots, ascending (the model's attribute order)
  int state = 0;  // x as a state index of the model (y = 0 stands for every y: legality and moves
                  // depend on x)
  std::vector<double> belief;
  double cost = 0;
  int next_action = -1;  // behavior awaited; -1: answered, awaiting the label
  int answer = -1;
  bool forced = false;
  std::vector<Step> steps;
};

// Everything session.json holds; the instances themselves are in instances.jsonl.
struct State {
  std::string dataset_dir;
  int generation = 0;             // models and Theta: state/gen_<generation>/
  double delta = 0;               // IE's delta of this generation's models
  std::size_t num_instances = 0;  // committed lines of instances.jsonl
  std::uintmax_t journal_bytes = 0;
  int labeled_since_retrain = 0;
  std::set<int> changed;  // attribute slots whose labeled data changed since the last retraining
  int num_queries = 0, num_labeled = 0, num_correct = 0;
  std::optional<Pending> pending;
  json last_retrain;  // what the last retraining did (null before the first)
};

json StepToJson(const Step& s) {
  json j = {{"action", s.action}, {"observation", s.observation}, {"sensed", s.sensed}};
  if (s.sensed) {
    j["trial_dir"] = s.trial_dir;
    j["object"] = s.key.object;
    j["behavior"] = s.key.behavior;
    j["trial"] = s.key.trial;
    j["rows"] = s.rows;
  }
  return j;
}

Step StepFromJson(const json& j) {
  Step s;
  s.action = j.at("action").get<std::string>();
  s.observation = j.at("observation").get<std::string>();
  s.sensed = j.at("sensed").get<bool>();
  if (s.sensed) {
    s.trial_dir = j.at("trial_dir").get<std::string>();
    s.key = {j.at("object").get<std::string>(), j.at("behavior").get<std::string>(),
             j.at("trial").get<int>()};
    s.rows = j.at("rows").get<std::vector<std::vector<double>>>();
  }
  return s;
}

json StateToJson(const State& s) {
  json j = {{"format", kFormat},
            {"dataset_dir", s.dataset_dir},
            {"generation", s.generation},
            {"delta", s.delta},
            {"num_instances", s.num_instances},
            {"journal_bytes", s.journal_bytes},
            {"labeled_since_retrain", s.labeled_since_retrain},
            {"changed", s.changed},
            {"num_queries", s.num_queries},
            {"num_labeled", s.num_labeled},
            {"num_correct", s.num_correct},
            {"last_retrain", s.last_retrain},
            {"pending", nullptr}};
  if (s.pending) {
    const Pending& p = *s.pending;
    json steps = json::array();
    for (const auto& step : p.steps) steps.push_back(StepToJson(step));
    j["pending"] = {{"object", p.object}, {"slots", p.slots},   {"state", p.state},
                    {"belief", p.belief}, {"cost", p.cost},     {"next_action", p.next_action},
                    {"answer", p.answer}, {"forced", p.forced}, {"steps", steps}};
  }
  return j;
}

State StateFromJson(const json& j) {
  if (j.value("format", "") != kFormat)
    throw std::runtime_error("format is not '" + std::string(kFormat) + "'");
  State s;
  s.dataset_dir = j.at("dataset_dir").get<std::string>();
  s.generation = j.at("generation").get<int>();
  s.delta = j.at("delta").get<double>();
  s.num_instances = j.at("num_instances").get<std::size_t>();
  s.journal_bytes = j.at("journal_bytes").get<std::uintmax_t>();
  s.labeled_since_retrain = j.at("labeled_since_retrain").get<int>();
  s.changed = j.at("changed").get<std::set<int>>();
  s.num_queries = j.at("num_queries").get<int>();
  s.num_labeled = j.at("num_labeled").get<int>();
  s.num_correct = j.at("num_correct").get<int>();
  s.last_retrain = j.at("last_retrain");
  const json& p = j.at("pending");
  if (!p.is_null()) {
    Pending pending;
    pending.object = p.at("object").get<std::string>();
    pending.slots = p.at("slots").get<std::vector<int>>();
    pending.state = p.at("state").get<int>();
    pending.belief = p.at("belief").get<std::vector<double>>();
    pending.cost = p.at("cost").get<double>();
    pending.next_action = p.at("next_action").get<int>();
    pending.answer = p.at("answer").get<int>();
    pending.forced = p.at("forced").get<bool>();
    for (const auto& step : p.at("steps")) pending.steps.push_back(StepFromJson(step));
    s.pending = std::move(pending);
  }
  return s;
}

// The exclusive lock of a state folder, released when the process ends, however it ends.
class StateLock {
 public:
  explicit StateLock(const fs::path& dir) {
    const fs::path path = dir / "lock";
    fd_ = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError("--state " + dir.string() + ": cannot create its lock file");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error("--state " + dir.string() +
                               ": another onral-session is using it (its lock is held)");
    }
  }
  ~StateLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  StateLock(const StateLock&) = delete;
  StateLock& operator=(const StateLock&) = delete;

 private:
  int fd_ = -1;
};

struct QueryPolicy {
  std::unique_ptr<plan::Pomdp> pomdp;
  plan::AlphaVectors policy;
};

}  // namespace

void SessionOptions::Validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("SessionOptions::" + what);
  };
  if (state_dir.empty()) fail("state_dir must not be empty");
  if (dataset_dir.empty()) fail("dataset_dir must not be empty");
  if (batch < 0) fail("batch must be >= 0");
  if (num_threads < 1) fail("num_threads must be >= 1");
  if (loop.strategy != plan::Strategy::kItrs &&
      loop.strategy != plan::Strategy::kRepeatedAssembly) {
    fail(
        "loop.strategy must be itrs or repeated-assembly (a session plans with a solved POMDP), "
        "got " +
        plan::StrategyName(loop.strategy));
  }
  loop.Validate();
}

class Session::Impl {
 public:
  explicit Impl(const SessionOptions& options) : options_(options) {
    options_.Validate();
    std::error_code error;
    fs::create_directories(options_.state_dir, error);
    CheckWritableFolder(options_.state_dir, "--state");
    lock_ = std::make_unique<StateLock>(options_.state_dir);
    RemoveStaleTemporaryFiles(options_.state_dir, true);  // left by a session that was killed
    LoadDatasetFolder();
    const fs::path state_file = options_.state_dir / "session.json";
    if (fs::exists(state_file, error)) {
      try {
        state_ = StateFromJson(ParseJsonStrictly(ReadFile(state_file), state_file.string()));
      } catch (const InputError&) {
        throw;
      } catch (const std::exception& e) {
        throw InputError(state_file.string() + ": " + e.what());
      }
      if (state_.dataset_dir != fs::absolute(options_.dataset_dir).lexically_normal().string()) {
        throw InputError("--dataset-dir " + options_.dataset_dir.string() + ": the state in " +
                         options_.state_dir.string() + " was started on " + state_.dataset_dir);
      }
      ReplayJournal();
    } else {
      Initialise();
    }
    // A retraining that was killed before its state was written left a newer generation.
    for (const auto& entry : fs::directory_iterator(options_.state_dir)) {
      const std::string name = entry.path().filename().string();
      if (entry.is_directory() && name.rfind("gen_", 0) == 0 &&
          name != GenerationDir(state_.generation).filename()) {
        fs::remove_all(entry.path());
      }
    }
    LoadGeneration();
  }

  std::string Handle(const std::string& line) {
    const State saved = state_;
    try {
      json request;
      try {
        request = ParseJsonStrictly(line, "request");
      } catch (const InputError& e) {
        throw RequestError(e.what());
      }
      if (!request.is_object()) throw RequestError("request: expected a JSON object");
      if (!request.contains("cmd") || !request["cmd"].is_string())
        throw RequestError("request: field 'cmd': expected a string");
      const std::string cmd = request["cmd"].get<std::string>();
      json reply;
      if (cmd == "query") {
        reply = Query(request);
      } else if (cmd == "observed") {
        reply = Observed(request, false);
      } else if (cmd == "failed") {
        reply = Observed(request, true);
      } else if (cmd == "label") {
        reply = Label(request);
      } else if (cmd == "retrain") {
        CheckFields(request, {"cmd"});
        if (state_.pending)
          throw RequestError("retrain: a query is pending; finish it (and label it) first");
        reply = {{"retrained", Retrain()}};
        CommitState();
      } else if (cmd == "cancel") {
        CheckFields(request, {"cmd"});
        if (!state_.pending) throw RequestError("cancel: no query is pending");
        reply = {{"cancelled", state_.pending->object}, {"steps", state_.pending->steps.size()}};
        state_.pending.reset();
        CommitState();
      } else if (cmd == "status") {
        CheckFields(request, {"cmd"});
        reply = Status();
      } else {
        throw RequestError("field 'cmd': unknown command '" + cmd +
                           "' (query, observed, failed, label, cancel, retrain, status)");
      }
      return reply.dump();
    } catch (const RequestError& e) {
      state_ = saved;
      return json{{"error", e.what()}}.dump();
    }
  }

 private:
  // ---- the dataset folder and the state ----

  void LoadDatasetFolder() {
    const fs::path dir = options_.dataset_dir;
    std::error_code error;
    if (!fs::is_directory(dir, error))
      throw InputError("--dataset-dir " + dir.string() + ": no such folder");
    for (const char* name : {"attributes.txt", "observation_model.csv", "labels.csv"}) {
      if (!fs::is_regular_file(dir / name, error))
        throw InputError((dir / name).string() + ": no such file (run onral-learn run first)");
    }
    learn::CheckLearnComplete(dir, "models/");
    dataset_ = learn::LoadDataset(dir / "features", dir / "labels.csv");
    attributes_ = learn::ReadAttributes(dir / "attributes.txt");
    for (const auto& a : attributes_) {
      const int index = dataset_.AttributeIndex(a);
      if (index < 0)
        throw InputError((dir / "attributes.txt").string() + ": attribute '" + a +
                         "' has no labels");
      slot_index_.push_back(index);
    }
    for (std::size_t b = 0; b < dataset_.behaviors.size(); ++b) {
      const std::string& name = dataset_.behaviors[b].behavior;
      const std::string role = plan::BehaviorRole(name);
      if (!plan::IsKnownRole(role)) continue;
      if (!options_.loop.costs.count(name) && !options_.loop.costs.count(role)) {
        throw InputError("costs: no cost for behavior '" + name + "'");
      }
      behaviors_.push_back(name);
      recorded_behavior_.push_back(b);
    }
    if (behaviors_.empty()) throw InputError(dir.string() + ": no behavior with a known role");
    IndexInstances();
  }

  void IndexInstances() {
    instance_of_.clear();
    for (std::size_t b = 0; b < dataset_.behaviors.size(); ++b) {
      const auto& data = dataset_.behaviors[b];
      for (std::size_t i = 0; i < data.num_instances(); ++i)
        instance_of_[{b, data.object[i], data.trial[i]}] = i;
    }
  }

  fs::path GenerationDir(int generation) const {
    return options_.state_dir / ("gen_" + std::to_string(generation));
  }
  fs::path JournalPath() const { return options_.state_dir / "instances.jsonl"; }

  double AutoDelta() const {
    std::size_t most = 0;
    for (std::size_t b : recorded_behavior_)
      most = std::max(most, dataset_.behaviors[b].num_instances());
    return static_cast<double>(most + 1);
  }

  // First use: generation 0 is trained as the loop trains after pretraining (every attribute,
  // on the dataset folder's instances), so every generation's Theta is the loop's for its data.
  void Initialise() {
    state_ = State{};
    state_.dataset_dir = fs::absolute(options_.dataset_dir).lexically_normal().string();
    const fs::path gen = GenerationDir(0);
    fs::remove_all(gen);
    for (int slot = 0; slot < static_cast<int>(attributes_.size()); ++slot)
      state_.changed.insert(slot);
    Retrain(false);
    std::ofstream(JournalPath(), std::ios::trunc).close();
    CommitState();
  }

  // The committed instances of the journal; a line a killed session appended is cut off.
  void ReplayJournal() {
    const fs::path path = JournalPath();
    std::error_code error;
    const std::uintmax_t size = fs::exists(path, error) ? fs::file_size(path) : 0;
    if (size < state_.journal_bytes) {
      throw InputError(path.string() + ": shorter (" + std::to_string(size) +
                       " bytes) than session.json records (" +
                       std::to_string(state_.journal_bytes) + ")");
    }
    if (size > state_.journal_bytes) fs::resize_file(path, state_.journal_bytes);
    std::ifstream in(path);
    std::string line;
    std::size_t count = 0;
    while (std::getline(in, line)) {
      ++count;
      ApplyInstance(ParseJsonStrictly(line, path.string() + ":" + std::to_string(count)));
    }
    if (count != state_.num_instances) {
      throw InputError(path.string() + ": " + std::to_string(count) +
                       " instances, session.json records " + std::to_string(state_.num_instances));
    }
  }

  // Adds an instance of the journal to the dataset; a recording already there gets its labels.
  void ApplyInstance(const json& record) {
    const std::string behavior = record.at("behavior").get<std::string>();
    const std::string object = record.at("object").get<std::string>();
    const int trial = record.at("trial").get<int>();
    const int b = dataset_.BehaviorIndex(behavior);
    if (b < 0)
      throw InputError(JournalPath().string() + ": behavior '" + behavior +
                       "' is not in the dataset");
    auto& data = dataset_.behaviors[b];
    std::vector<std::int8_t> labels(dataset_.attributes.size(), -1);
    for (const auto& [name, value] : record.at("labels").items()) {
      const int a = dataset_.AttributeIndex(name);
      if (a < 0)
        throw InputError(JournalPath().string() + ": attribute '" + name +
                         "' is not in the dataset");
      labels[a] = static_cast<std::int8_t>(value.get<int>());
    }
    const auto key = std::make_tuple(static_cast<std::size_t>(b), object, trial);
    const auto it = instance_of_.find(key);
    if (it != instance_of_.end()) {
      for (std::size_t a = 0; a < labels.size(); ++a) {
        if (labels[a] >= 0) data.labels[a][it->second] = labels[a];
      }
      return;
    }
    const auto rows = record.at("rows").get<std::vector<std::vector<double>>>();
    std::vector<std::span<const double>> spans;
    for (const auto& row : rows) spans.emplace_back(row.data(), row.size());
    instance_of_[key] = learn::AddInstance(&data, object, trial, spans, labels);
  }

  void CommitState() {
    WriteFileAtomically(options_.state_dir / "session.json", StateToJson(state_).dump() + "\n");
  }

  void LoadGeneration() {
    const fs::path gen = GenerationDir(state_.generation);
    models_ = learn::LoadModels(gen / "models");
    theta_ = learn::ReadObservationModel(gen / "observation_model.csv");
    policies_.clear();
    classifiers_.assign(attributes_.size(),
                        std::vector<const learn::FusedClassifier*>(behaviors_.size(), nullptr));
    for (std::size_t a = 0; a < attributes_.size(); ++a) {
      const int ma = models_.AttributeIndex(attributes_[a]);
      if (ma < 0)
        throw InputError((gen / "models").string() + ": no models of attribute '" + attributes_[a] +
                         "'");
      for (std::size_t b = 0; b < behaviors_.size(); ++b) {
        const int mb = models_.BehaviorIndex(behaviors_[b]);
        if (mb < 0)
          throw InputError((gen / "models").string() + ": no models of behavior '" + behaviors_[b] +
                           "'");
        classifiers_[a][b] = &models_.fused[mb][ma];
      }
    }
  }

  // ---- planning, as the loop plans ----

  double Cost(int behavior) const {
    const std::string& name = behaviors_[behavior];
    auto it = options_.loop.costs.find(name);
    if (it == options_.loop.costs.end()) it = options_.loop.costs.find(plan::BehaviorRole(name));
    return it->second;
  }

  // The loop's limits of a trial of N attributes (LoopOptions defaults resolved as it does).
  std::pair<int, double> Limits(int n) const {
    const double budget =
        options_.loop.budget_seconds > 0 ? options_.loop.budget_seconds : (n == 1 ? 50 : 80);
    const double seconds =
        options_.loop.max_trial_seconds > 0 ? options_.loop.max_trial_seconds : 4 * budget;
    return {options_.loop.max_steps, seconds};
  }

  std::string QueryName(const std::vector<int>& slots) const {
    std::string name;
    for (int a : slots) name += (name.empty() ? "" : "+") + attributes_[a];
    return name;
  }

  const QueryPolicy& Policy(const std::vector<int>& slots) {
    auto it = policies_.find(slots);
    if (it != policies_.end()) return it->second;
    std::vector<std::string> names;
    for (int a : slots) names.push_back(attributes_[a]);
    plan::OnralModelOptions model =
        plan::QueryModelOptions(options_.loop, std::move(names), behaviors_);
    model.itrs.delta = state_.delta;  // fixed per generation
    QueryPolicy built;
    built.pomdp = std::make_unique<plan::Pomdp>(plan::BuildOnralModel(theta_, model));
    // Solved once per generation and query; the file is the cache a restarted session reads.
    const fs::path file =
        GenerationDir(state_.generation) / "policies" / (QueryName(slots) + ".alpha");
    std::error_code error;
    if (fs::is_regular_file(file, error)) {
      built.policy = plan::ReadAlphaFile(file, built.pomdp->num_states());
    } else {
      built.policy = plan::SolvePomdp(*built.pomdp, options_.loop.solver).policy;
      plan::WriteAlphaFile(file, built.policy);
    }
    return policies_.emplace(slots, std::move(built)).first->second;
  }

  // The reply after a step: the next action, or the answer.
  json StepReply(const Pending& p) const {
    if (p.next_action >= 0) return {{"action", behaviors_[p.next_action]}};
    const int n = static_cast<int>(p.slots.size());
    const std::vector<double> y = plan::MarginalY(p.belief, n);
    json answer = json::object(), belief = json::object(), steps = json::array();
    for (int i = 0; i < n; ++i) {
      double marginal = 0;
      for (std::size_t v = 0; v < y.size(); ++v) marginal += ((v >> i) & 1) ? y[v] : 0.0;
      answer[attributes_[p.slots[i]]] = ((p.answer >> i) & 1) == 1;
      belief[attributes_[p.slots[i]]] = marginal;
    }
    for (const auto& s : p.steps)
      steps.push_back({{"action", s.action}, {"observation", s.observation}});
    return {{"answer", answer}, {"belief", belief}, {"forced", p.forced}, {"steps", steps}};
  }

  void Advance(Pending* p) {
    const QueryPolicy& qp = Policy(p->slots);
    const auto [max_steps, max_seconds] = Limits(static_cast<int>(p->slots.size()));
    const plan::LoopStep next =
        plan::ChooseLoopStep(*qp.pomdp, qp.policy, p->belief, p->state,
                             static_cast<int>(p->steps.size()), p->cost, max_steps, max_seconds);
    p->next_action = next.action;
    p->answer = next.answer;
    p->forced = next.forced;
  }

  // ---- requests ----

  static void CheckFields(const json& request, const std::set<std::string>& allowed) {
    for (const auto& [key, value] : request.items()) {
      if (!allowed.count(key))
        throw RequestError("field '" + key + "': not a field of " +
                           request["cmd"].get<std::string>());
    }
  }

  json Query(const json& request) {
    CheckFields(request, {"cmd", "object", "attributes"});
    if (state_.pending) {
      throw RequestError(
          std::string("query: the query on ") + state_.pending->object + " is pending (" +
          (state_.pending->next_action >= 0 ? "awaiting observed or failed" : "awaiting label") +
          ")");
    }
    if (!request.contains("object") || !request["object"].is_string())
      throw RequestError("query: field 'object': expected a string");
    const std::string object = request["object"].get<std::string>();
    if (object.empty() || object.find_first_of("/,\n") != std::string::npos) {
      throw RequestError("query: field 'object': expected a name without '/' or ',', got '" +
                         object + "'");
    }
    if (!request.contains("attributes") || !request["attributes"].is_array() ||
        request["attributes"].empty() || request["attributes"].size() > 4) {
      throw RequestError("query: field 'attributes': expected an array of 1 to 4 attribute names");
    }
    Pending p;
    p.object = object;
    for (const auto& name : request["attributes"]) {
      const auto it = name.is_string() ? std::find(attributes_.begin(), attributes_.end(),
                                                   name.get<std::string>())
                                       : attributes_.end();
      if (it == attributes_.end()) {
        std::string known;
        for (const auto& a : attributes_) known += (known.empty() ? "" : ", ") + a;
        throw RequestError("query: field 'attributes': " + name.dump() +
                           " is not a learned attribute (" + known + ")");
      }
      const int slot = static_cast<int>(it - attributes_.begin());
      if (std::find(p.slots.begin(), p.slots.end(), slot) != p.slots.end()) {
        throw RequestError("query: field 'attributes': " + name.dump() + " appears twice");
      }
      p.slots.push_back(slot);
    }
    std::sort(p.slots.begin(), p.slots.end());
    p.belief = Policy(p.slots).pomdp->initial_belief();
    Advance(&p);
    state_.pending = std::move(p);
    ++state_.num_queries;
    CommitState();
    return StepReply(*state_.pending);
  }

  json Observed(const json& request, bool failed) {
    const std::string cmd = failed ? "failed" : "observed";
    CheckFields(request,
                failed ? std::set<std::string>{"cmd"} : std::set<std::string>{"cmd", "trial_dir"});
    if (!state_.pending) throw RequestError(cmd + ": no query is pending (send query first)");
    Pending p = *state_.pending;
    if (p.next_action < 0)
      throw RequestError(cmd + ": the query on " + p.object + " is answered; send label");
    const int action = p.next_action;
    Step step;
    step.action = behaviors_[action];
    const QueryPolicy& qp = Policy(p.slots);
    const int Y = 1 << p.slots.size();
    int observation = Y;  // none
    if (!failed) {
      if (!request.contains("trial_dir") || !request["trial_dir"].is_string()) {
        throw RequestError("observed: field 'trial_dir': expected a string");
      }
      fs::path dir = request["trial_dir"].get<std::string>();
      if (dir.is_relative() && !options_.recordings_dir.empty())
        dir = options_.recordings_dir / dir;
      TrialKey key;
      TrialFeatures features;
      try {
        key = ParseTrialDir(dir);
        if (key.object != p.object) {
          throw RequestError("observed: field 'trial_dir': " + dir.string() + " is a trial of " +
                             key.object + ", the query is on " + p.object);
        }
        if (key.behavior != step.action) {
          throw RequestError("observed: field 'trial_dir': " + dir.string() + " is a trial of " +
                             key.behavior + ", the action awaited is " + step.action);
        }
        const auto& data = dataset_.behaviors[recorded_behavior_[action]];
        features = ExtractTrial(dir, key, data.modalities, data.widths,
                                options_.state_dir / "extract", options_.num_threads);
      } catch (const InputError& e) {
        throw RequestError(std::string("observed: ") + e.what());
      }
      plan::DrawnTrial drawn;
      drawn.instance = 0;
      for (const auto& row : features.rows) drawn.rows.emplace_back(row.data(), row.size());
      std::vector<const learn::FusedClassifier*> classifiers;
      for (int a : p.slots) classifiers.push_back(classifiers_[a][action]);
      observation = plan::ObserveTrial(classifiers, drawn);
      step.sensed = true;
      step.trial_dir = dir.string();
      step.key = key;
      step.rows = std::move(features.rows);
      p.state = plan::LoopSuccessorState(*qp.pomdp, action, p.state);
    }
    p.cost += Cost(action);
    step.observation = qp.pomdp->observation_name(observation);
    // P(z | b, a) > 0 always with smoothed Theta; keep the belief rather than divide by 0 (as the
    // loop).
    if (plan::ObservationProbability(*qp.pomdp, p.belief, action, observation) > 0) {
      p.belief = plan::UpdateBelief(*qp.pomdp, p.belief, action, observation);
    }
    p.steps.push_back(std::move(step));
    Advance(&p);
    state_.pending = std::move(p);
    CommitState();
    return StepReply(*state_.pending);
  }

  json ThetaOf(const std::vector<int>& slots) const {
    json theta = json::object();
    for (int a : slots) {
      json per = json::object();
      for (const auto& behavior : behaviors_) {
        const auto* e = theta_.Find(attributes_[a], behavior);
        if (e == nullptr) continue;
        per[behavior] = {{"tp", e->tp}, {"fp", e->fp},       {"fn", e->fn},
                         {"tn", e->tn}, {"kappa", e->kappa}, {"n_labeled", e->n_labeled}};
      }
      theta[attributes_[a]] = per;
    }
    return theta;
  }

  json Label(const json& request) {
    CheckFields(request, {"cmd", "values"});
    if (!state_.pending || state_.pending->next_action >= 0) {
      throw RequestError(state_.pending
                             ? "label: the query on " + state_.pending->object +
                                   " awaits observed or failed"
                             : "label: no query is awaiting its label (send query first)");
    }
    const Pending p = *state_.pending;
    if (!request.contains("values") || !request["values"].is_object()) {
      throw RequestError("label: field 'values': expected an object {attribute: true|false}");
    }
    const json& values = request["values"];
    int truth = 0;
    for (std::size_t i = 0; i < p.slots.size(); ++i) {
      const std::string& name = attributes_[p.slots[i]];
      if (!values.contains(name) || !values[name].is_boolean()) {
        throw RequestError("label: field 'values." + name + "': expected true or false");
      }
      if (values[name].get<bool>()) truth |= 1 << i;
    }
    for (const auto& [name, value] : values.items()) {
      const bool queried = std::any_of(p.slots.begin(), p.slots.end(),
                                       [&](int a) { return attributes_[a] == name; });
      if (!queried)
        throw RequestError("label: field 'values." + name + "': not an attribute of the query");
    }
    const bool correct = truth == p.answer;
    const std::vector<std::int8_t> slot_labels =
        plan::FeedbackLabels(p.slots, truth, correct, attributes_.size(), options_.always_learn);
    json labels = json::object();
    for (std::size_t a = 0; a < attributes_.size(); ++a) {
      if (slot_labels[a] >= 0) labels[attributes_[a]] = static_cast<int>(slot_labels[a]);
    }
    std::set<int>
        learned;  // as the loop: an attribute changes when a sensed instance got its label
    for (int a : p.slots) {
      if (slot_labels[a] >= 0) learned.insert(a);
    }
    // Journal first, then session.json: a kill in between leaves lines the next start cuts off.
    std::string lines;
    int added = 0;
    for (const auto& step : p.steps) {
      if (!step.sensed) continue;
      const json record = {
          {"behavior", step.key.behavior}, {"object", step.key.object}, {"trial", step.key.trial},
          {"trial_dir", step.trial_dir},   {"labels", labels},          {"rows", step.rows}};
      lines += record.dump() + "\n";
      ApplyInstance(record);
      ++added;
      state_.changed.insert(learned.begin(), learned.end());
    }
    {
      std::ofstream out(JournalPath(), std::ios::app | std::ios::binary);
      out << lines;
      out.flush();
      if (!out) throw std::runtime_error(JournalPath().string() + ": cannot append");
    }
    state_.journal_bytes += lines.size();
    state_.num_instances += added;
    state_.pending.reset();
    ++state_.num_labeled;
    state_.num_correct += correct;
    ++state_.labeled_since_retrain;
    const int batch = options_.batch > 0                   ? options_.batch
                      : options_.loop.trials_per_batch > 0 ? options_.loop.trials_per_batch
                      : p.slots.size() == 1                ? 40
                                                           : 50;
    json retrained = nullptr;
    if (state_.labeled_since_retrain >= batch) retrained = Retrain();
    CommitState();
    return {{"correct", correct},
            {"added", added},
            {"learned", !labels.empty()},
            {"retrained", retrained},
            {"theta", ThetaOf(p.slots)}};
  }

  // The loop's retraining: the attributes whose labeled data changed since the last one are
  // cross-validated and trained (the others keep theirs), Theta rebuilt; a new generation,
  // named in session.json last. `next`: false for generation 0 (no previous one).
  json Retrain(bool next = true) {
    learn::LearnOptions learn = options_.loop.learn;
    learn.num_threads = options_.num_threads;
    learn.folds.seed = plan::DeriveSeed(options_.loop.seed, 0, 0);  // the loop's fold seed
    const int generation = state_.generation + (next ? 1 : 0);
    const fs::path previous = next ? GenerationDir(state_.generation) : fs::path();
    fs::remove_all(GenerationDir(generation));
    const GenerationUpdate update =
        WriteGeneration(dataset_, attributes_, slot_index_, state_.changed, learn, previous,
                        GenerationDir(generation));
    state_.generation = generation;
    state_.delta = options_.loop.auto_delta ? AutoDelta() : options_.loop.itrs.delta;
    state_.labeled_since_retrain = 0;
    state_.changed.clear();
    state_.last_retrain = {{"generation", state_.generation},
                           {"instances", state_.num_instances},
                           {"retrained", update.retrained},
                           {"kept", update.kept}};
    LoadGeneration();
    return state_.last_retrain;
  }

  json Status() const {
    json j = {{"generation", state_.generation},
              {"instances_added", state_.num_instances},
              {"queries", state_.num_queries},
              {"labeled", state_.num_labeled},
              {"correct", state_.num_correct},
              {"labeled_since_retrain", state_.labeled_since_retrain},
              {"delta", state_.delta},
              {"attributes", attributes_},
              {"behaviors", behaviors_},
              {"last_retrain", state_.last_retrain},
              {"pending", nullptr}};
    if (state_.pending) {
      const Pending& p = *state_.pending;
      json attributes = json::array(), steps = json::array();
      for (int a : p.slots) attributes.push_back(attributes_[a]);
      for (const auto& s : p.steps)
        steps.push_back({{"action", s.action}, {"observation", s.observation}});
      j["pending"] = {{"object", p.object},
                      {"attributes", attributes},
                      {"waiting_for", p.next_action >= 0 ? "observed" : "label"},
                      {"steps", steps}};
      if (p.next_action >= 0)
        j["pending"]["action"] = behaviors_[p.next_action];
      else
        j["pending"]["answer"] = StepReply(p)["answer"];
    }
    return j;
  }

  SessionOptions options_;
  std::unique_ptr<StateLock> lock_;
  learn::Dataset dataset_;               // the dataset folder's instances, then the session's
  std::vector<std::string> attributes_;  // attributes.txt: the slots
  std::vector<int> slot_index_;          // slot -> dataset attribute
  std::vector<std::string> behaviors_;   // POMDP behavior order (as the loop's)
  std::vector<std::size_t> recorded_behavior_;  // POMDP behavior -> dataset behavior
  std::map<std::tuple<std::size_t, std::string, int>, std::size_t> instance_of_;
  State state_;
  learn::ModelSet models_;
  learn::ObservationModel theta_;
  std::vector<std::vector<const learn::FusedClassifier*>> classifiers_;  // [slot][behavior]
  std::map<std::vector<int>, QueryPolicy> policies_;
};

Session::Session(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Session::~Session() = default;

std::unique_ptr<Session> Session::Open(const SessionOptions& options) {
  return std::unique_ptr<Session>(new Session(std::make_unique<Impl>(options)));
}

std::string Session::Handle(const std::string& request) { return impl_->Handle(request); }

}  // namespace onral::session
