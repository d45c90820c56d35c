// onral-session's requests (session/requests.h): one line parsed and each field read as the
// session reads it, for a dataset with the attributes red, empty and heavy.
#include <cstdint>
#include <exception>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "session/requests.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace onral::session;
  const std::vector<std::string> attributes = {"red", "empty", "heavy"};
  try {
    const nlohmann::json request =
        ParseRequest(std::string(reinterpret_cast<const char*>(data), size));
    CheckFields(request, {"cmd", "object", "attributes", "trial_dir", "values"});
    if (request.contains("object")) (void)QueryObject(request);
    std::vector<int> slots = {0, 2};
    if (request.contains("attributes")) slots = QuerySlots(request, attributes);
    if (request.contains("trial_dir")) (void)ObservedTrialDir(request, "recordings");
    if (request.contains("values")) (void)LabelTruth(request, slots, attributes);
  } catch (const std::exception&) {
  }
  return 0;
}
