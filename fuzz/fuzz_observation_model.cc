// observation_model.csv (learn/observation_model.h ReadObservationModel), then the lookups
// plan makes on it.
#include <cstdint>
#include <exception>

#include "fuzz/fuzz_util.h"
#include "learn/observation_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path =
      onral::fuzz::WriteScratchFile("observation_model.csv", onral::fuzz::AsText(data, size));
  try {
    const auto model = onral::learn::ReadObservationModel(path);
    for (const auto& b : model.Behaviors()) {
      for (const auto& a : model.Attributes()) {
        if (const auto* entry = model.Find(a, b)) {
          for (bool y : {false, true})
            for (bool z : {false, true}) entry->Probability(y, z);
        }
      }
    }
  } catch (const std::exception&) {
  }
  return 0;
}
