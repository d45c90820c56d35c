#include "session/requests.h"

#include <algorithm>

#include "common/csv.h"
#include "common/json_strict.h"

namespace onral::session {
using nlohmann::json;

json ParseRequest(const std::string& line) {
  json request;
  try {
    request = ParseJsonStrictly(line, "request");
  } catch (const InputError& e) {
    throw RequestError(e.what());
  }
  if (!request.is_object()) throw RequestError("request: expected a JSON object");
  if (!request.contains("cmd") || !request["cmd"].is_string())
    throw RequestError("request: field 'cmd': expected a string");
  return request;
}

void CheckFields(const json& request, const std::set<std::string>& allowed) {
  for (const auto& [key, value] : request.items()) {
    if (!allowed.count(key))
      throw RequestError("field '" + key + "': not a field of " +
                         request["cmd"].get<std::string>());
  }
}

std::string QueryObject(const json& request) {
  if (!request.contains("object") || !request["object"].is_string())
    throw RequestError("query: field 'object': expected a string");
  const std::string object = request["object"].get<std::string>();
  if (object.empty() || object.find_first_of("/,\n") != std::string::npos) {
    throw RequestError("query: field 'object': expected a name without '/' or ',', got '" + object +
                       "'");
  }
  return object;
}

std::vector<int> QuerySlots(const json& request, const std::vector<std::string>& attributes) {
  if (!request.contains("attributes") || !request["attributes"].is_array() ||
      request["attributes"].empty() || request["attributes"].size() > 4) {
    throw RequestError("query: field 'attributes': expected an array of 1 to 4 attribute names");
  }
  std::vector<int> slots;
  for (const auto& name : request["attributes"]) {
    const auto it = name.is_string()
                        ? std::find(attributes.begin(), attributes.end(), name.get<std::string>())
                        : attributes.end();
    if (it == attributes.end()) {
      std::string known;
      for (const auto& a : attributes) known += (known.empty() ? "" : ", ") + a;
      throw RequestError("query: field 'attributes': " + name.dump() +
                         " is not a learned attribute (" + known + ")");
    }
    const int slot = static_cast<int>(it - attributes.begin());
    if (std::find(slots.begin(), slots.end(), slot) != slots.end()) {
      throw RequestError("query: field 'attributes': " + name.dump() + " appears twice");
    }
    slots.push_back(slot);
  }
  std::sort(slots.begin(), slots.end());
  return slots;
}

std::filesystem::path ObservedTrialDir(const json& request,
                                       const std::filesystem::path& recordings_dir) {
  if (!request.contains("trial_dir") || !request["trial_dir"].is_string()) {
    throw RequestError("observed: field 'trial_dir': expected a string");
  }
  std::filesystem::path dir = request["trial_dir"].get<std::string>();
  if (dir.is_relative() && !recordings_dir.empty()) dir = recordings_dir / dir;
  return dir;
}

int LabelTruth(const json& request, const std::vector<int>& slots,
               const std::vector<std::string>& attributes) {
  if (!request.contains("values") || !request["values"].is_object()) {
    throw RequestError("label: field 'values': expected an object {attribute: true|false}");
  }
  const json& values = request["values"];
  int truth = 0;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const std::string& name = attributes[slots[i]];
    if (!values.contains(name) || !values[name].is_boolean()) {
      throw RequestError("label: field 'values." + name + "': expected true or false");
    }
    if (values[name].get<bool>()) truth |= 1 << i;
  }
  for (const auto& item : values.items()) {
    const std::string& name = item.key();  // a structured binding clang 14 cannot capture
    const bool queried =
        std::any_of(slots.begin(), slots.end(), [&](int a) { return attributes[a] == name; });
    if (!queried)
      throw RequestError("label: field 'values." + name + "': not an attribute of the query");
  }
  return truth;
}

}  // namespace onral::session
