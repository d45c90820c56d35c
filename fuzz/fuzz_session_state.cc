// onral-session's state (session/session_state.h): session.json parsed, read and checked against
// a dataset of 3 attributes and 4 behaviors, then written back.
#include <cstdint>
#include <exception>
#include <nlohmann/json.hpp>

#include "session/session_state.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto json = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return 0;
  try {
    const onral::session::SessionState state = onral::session::StateFromJson(json);
    onral::session::CheckState(state, 3, 4);
    (void)onral::session::StateToJson(state).dump();
  } catch (const std::exception&) {
  }
  return 0;
}
