// Experiment config JSON (plan/experiment/config.h): parse the JSON, then the config. Without
// a "costs" key the parser reads <dataset_dir>/costs.csv, which is usually absent: an error.
#include <cstdint>
#include <exception>
#include <nlohmann/json.hpp>

#include "fuzz/fuzz_util.h"
#include "plan/experiment/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto json = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return 0;
  try {
    onral::plan::ParseExperimentConfig(json, "input.json");
  } catch (const std::exception&) {
  }
  return 0;
}
