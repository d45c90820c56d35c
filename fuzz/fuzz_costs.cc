// Action costs files (plan/onral_model.h ReadActionCosts): `behavior,cost` CSV or
// space/tab-separated `behavior cost` lines.
#include <cstdint>
#include <exception>

#include "fuzz/fuzz_util.h"
#include "plan/onral_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = onral::fuzz::WriteScratchFile("costs.csv", onral::fuzz::AsText(data, size));
  try {
    onral::plan::ReadActionCosts(path);
  } catch (const std::exception&) {
  }
  return 0;
}
