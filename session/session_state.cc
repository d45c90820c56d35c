#include "session/session_state.h"

#include <stdexcept>

namespace onral::session {
using nlohmann::json;

namespace {

constexpr const char kFormat[] = "onral-session 1";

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

json PendingToJson(const PendingQuery& p) {
  json steps = json::array();
  for (const auto& step : p.steps) steps.push_back(StepToJson(step));
  return {{"index", p.index},
          {"object", p.object},
          {"slots", p.slots},
          {"state", p.state},
          {"belief", p.belief},
          {"cost", p.cost},
          {"next_action", p.next_action},
          {"answer", p.answer},
          {"forced", p.forced},
          {"steps", steps}};
}

PendingQuery PendingFromJson(const json& p) {
  PendingQuery pending;
  pending.index = p.value("index", 0);
  pending.object = p.at("object").get<std::string>();
  pending.slots = p.at("slots").get<std::vector<int>>();
  pending.state = p.at("state").get<int>();
  pending.belief = p.at("belief").get<std::vector<double>>();
  pending.cost = p.at("cost").get<double>();
  pending.next_action = p.at("next_action").get<int>();
  pending.answer = p.at("answer").get<int>();
  pending.forced = p.at("forced").get<bool>();
  for (const auto& step : p.at("steps")) pending.steps.push_back(StepFromJson(step));
  return pending;
}

json TrialToJson(const plan::LabeledTrial& t) {
  return {{"query", t.query},
          {"observations", t.observations},
          {"answer", t.answer},
          {"correct", t.correct}};
}

plan::LabeledTrial TrialFromJson(const json& j) {
  plan::LabeledTrial t;
  t.query = j.at("query").get<std::vector<int>>();
  t.observations = j.at("observations").get<std::vector<std::pair<int, int>>>();
  t.answer = j.at("answer").get<int>();
  t.correct = j.at("correct").get<bool>();
  return t;
}

}  // namespace

json StateToJson(const SessionState& s) {
  json j = {{"format", kFormat},
            {"dataset_dir", s.dataset_dir},
            {"strategy", s.strategy},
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
  if (s.pending) j["pending"] = PendingToJson(*s.pending);
  json trials = json::array();
  for (const auto& t : s.fit_trials) trials.push_back(TrialToJson(t));
  j["calibration"] = {{"fit_trials", trials},
                      {"earlier_queries", s.earlier_queries},
                      {"batch_queries", s.batch_queries},
                      {"trained_labels", s.trained_labels},
                      {"reliability", s.reliability}};
  return j;
}

SessionState StateFromJson(const json& j) {
  if (j.value("format", "") != kFormat)
    throw std::runtime_error("format is not '" + std::string(kFormat) + "'");
  SessionState s;
  s.dataset_dir = j.at("dataset_dir").get<std::string>();
  s.strategy = j.value("strategy", "");  // empty in states that predate it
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
  if (!p.is_null()) s.pending = PendingFromJson(p);
  if (j.contains("calibration")) {  // absent in states of sessions that predate it
    const json& c = j.at("calibration");
    for (const auto& t : c.at("fit_trials")) s.fit_trials.push_back(TrialFromJson(t));
    s.earlier_queries = c.at("earlier_queries").get<std::set<std::pair<std::string, int>>>();
    s.batch_queries = c.at("batch_queries").get<std::set<std::pair<std::string, int>>>();
    s.trained_labels = c.at("trained_labels").get<plan::ObjectLabels>();
    s.reliability = c.at("reliability").get<double>();
  }
  return s;
}

void CheckState(const SessionState& s, std::size_t num_attributes, std::size_t num_behaviors) {
  const auto fail = [](const std::string& what) { throw std::runtime_error(what); };
  const auto slot = [&](int a, const std::string& field) {
    if (a < 0 || static_cast<std::size_t>(a) >= num_attributes)
      fail(field + ": attribute slot " + std::to_string(a) + " is not one of the " +
           std::to_string(num_attributes) + " attributes");
  };
  const auto query = [&](const std::vector<int>& slots, const std::string& field) {
    if (slots.empty() || slots.size() > 4) fail(field + ": 1 to 4 attributes expected");
    for (std::size_t i = 0; i < slots.size(); ++i) {
      slot(slots[i], field);
      if (i > 0 && slots[i] <= slots[i - 1]) fail(field + ": not ascending");
    }
  };
  if (s.generation < 0) fail("generation is negative");
  if (s.labeled_since_retrain < 0 || s.num_queries < 0 || s.num_labeled < 0 || s.num_correct < 0 ||
      s.num_correct > s.num_labeled || s.num_labeled > s.num_queries)
    fail("the counts of queries, labeled and correct ones disagree");
  for (int a : s.changed) slot(a, "changed");
  if (s.pending) {
    const PendingQuery& p = *s.pending;
    query(p.slots, "pending.slots");
    const int y = 1 << p.slots.size();
    if (p.index < 0 || p.index >= s.num_queries) fail("pending.index is not a query's");
    if (p.state < 0) fail("pending.state is negative");
    if (p.next_action < -1 || p.next_action >= static_cast<int>(num_behaviors))
      fail("pending.next_action is not a behavior's index");
    if (p.next_action < 0 && (p.answer < 0 || p.answer >= y))
      fail("pending.answer is not a value of the query's attributes");
    if (!(p.cost >= 0)) fail("pending.cost is not a cost");
  }
  for (const auto& t : s.fit_trials) {
    query(t.query, "calibration.fit_trials");
    const int y = 1 << t.query.size();
    if (t.answer < 0 || t.answer >= y) fail("calibration.fit_trials: an answer out of range");
    for (const auto& [behavior, z] : t.observations) {
      if (behavior < 0 || static_cast<std::size_t>(behavior) >= num_behaviors || z < 0 || z >= y)
        fail("calibration.fit_trials: an observation out of range");
    }
  }
  for (const auto* pairs : {&s.earlier_queries, &s.batch_queries}) {
    for (const auto& pair : *pairs) slot(pair.second, "calibration's queried pairs");
  }
  for (const auto& [object, labels] : s.trained_labels) {
    if (labels.size() != num_attributes)
      fail("calibration.trained_labels: " + object + " has " + std::to_string(labels.size()) +
           " labels, not " + std::to_string(num_attributes));
    for (std::int8_t label : labels) {
      if (label < -1 || label > 1) fail("calibration.trained_labels: a label not -1, 0 or 1");
    }
  }
  if (!(s.reliability >= 0 && s.reliability <= 1)) fail("calibration.reliability not in [0, 1]");
}

}  // namespace onral::session
