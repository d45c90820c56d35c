#include "session/session_state.h"

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/json_strict.h"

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
             JsonInt(j.at("trial"), "trial")};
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
  pending.index = p.contains("index") ? JsonInt(p.at("index"), "pending.index") : 0;
  pending.object = p.at("object").get<std::string>();
  pending.slots = JsonInts(p.at("slots"), "pending.slots");
  pending.state = JsonInt(p.at("state"), "pending.state");
  pending.belief = p.at("belief").get<std::vector<double>>();
  pending.cost = p.at("cost").get<double>();
  pending.next_action = JsonInt(p.at("next_action"), "pending.next_action");
  pending.answer = JsonInt(p.at("answer"), "pending.answer");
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
  const std::string what = "calibration.fit_trials";
  t.query = JsonInts(j.at("query"), what);
  for (const auto& o : j.at("observations")) {
    const std::vector<int> pair = JsonInts(o, what);
    if (pair.size() != 2) throw std::runtime_error(what + ": an observation is not a pair");
    t.observations.push_back({pair[0], pair[1]});
  }
  t.answer = JsonInt(j.at("answer"), what);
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
  s.generation = JsonInt(j.at("generation"), "generation");
  s.delta = j.at("delta").get<double>();
  constexpr long long kMost = std::numeric_limits<long long>::max();
  s.num_instances = JsonInteger(j.at("num_instances"), "num_instances", 0, kMost);
  s.journal_bytes = JsonInteger(j.at("journal_bytes"), "journal_bytes", 0, kMost);
  s.labeled_since_retrain = JsonInt(j.at("labeled_since_retrain"), "labeled_since_retrain");
  for (int a : JsonInts(j.at("changed"), "changed")) s.changed.insert(a);
  s.num_queries = JsonInt(j.at("num_queries"), "num_queries");
  s.num_labeled = JsonInt(j.at("num_labeled"), "num_labeled");
  s.num_correct = JsonInt(j.at("num_correct"), "num_correct");
  s.last_retrain = j.at("last_retrain");
  const json& p = j.at("pending");
  if (!p.is_null()) s.pending = PendingFromJson(p);
  if (j.contains("calibration")) {  // absent in states of sessions that predate it
    const json& c = j.at("calibration");
    for (const auto& t : c.at("fit_trials")) s.fit_trials.push_back(TrialFromJson(t));
    for (const char* key : {"earlier_queries", "batch_queries"}) {
      auto& pairs = key[0] == 'e' ? s.earlier_queries : s.batch_queries;
      const std::string what = std::string("calibration.") + key;
      for (const auto& pair : c.at(key)) {
        if (!pair.is_array() || pair.size() != 2)
          throw std::runtime_error(what + ": not an (object, slot) pair");
        pairs.insert({pair[0].get<std::string>(), JsonInt(pair[1], what)});
      }
    }
    for (const auto& [object, labels] : c.at("trained_labels").items()) {
      std::vector<std::int8_t>& out = s.trained_labels[object];
      for (const auto& label : labels)
        out.push_back(
            static_cast<std::int8_t>(JsonInteger(label, "calibration.trained_labels", -1, 1)));
    }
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
