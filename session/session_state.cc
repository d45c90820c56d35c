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
  return {{"object", p.object}, {"slots", p.slots},   {"state", p.state},
          {"belief", p.belief}, {"cost", p.cost},     {"next_action", p.next_action},
          {"answer", p.answer}, {"forced", p.forced}, {"steps", steps}};
}

PendingQuery PendingFromJson(const json& p) {
  PendingQuery pending;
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

}  // namespace

json StateToJson(const SessionState& s) {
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
  if (s.pending) j["pending"] = PendingToJson(*s.pending);
  return j;
}

SessionState StateFromJson(const json& j) {
  if (j.value("format", "") != kFormat)
    throw std::runtime_error("format is not '" + std::string(kFormat) + "'");
  SessionState s;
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
  if (!p.is_null()) s.pending = PendingFromJson(p);
  return s;
}

}  // namespace onral::session
