#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace onral::session {

/// A request the session refuses: the reply is {"error": what}, nothing changes.
class RequestError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Each throws RequestError naming the field and what it expected; a session calls them in the
// protocol's error order (unknown fields, then its own state, then the values).

/// A request line: a JSON object whose "cmd" is a string.
nlohmann::json ParseRequest(const std::string& line);

/// Every field of `request` is one of `allowed`.
void CheckFields(const nlohmann::json& request, const std::set<std::string>& allowed);

/// query's "object": a name without '/', ',' or a newline.
std::string QueryObject(const nlohmann::json& request);

/// query's "attributes": 1 to 4 names of `attributes`, none twice; their slots, ascending.
std::vector<int> QuerySlots(const nlohmann::json& request,
                            const std::vector<std::string>& attributes);

/// observed's "trial_dir", a relative one taken from `recordings_dir` when that is not empty.
std::filesystem::path ObservedTrialDir(const nlohmann::json& request,
                                       const std::filesystem::path& recordings_dir);

/// label's "values": true or false for each attribute of the query (`slots` of
/// `attributes`) and nothing else; the truth as a bit mask, bit i for slots[i].
int LabelTruth(const nlohmann::json& request, const std::vector<int>& slots,
               const std::vector<std::string>& attributes);

}  // namespace onral::session
