// `.alpha` policy files (plan/alpha_vectors.h): parse, then use the policy as a controller does
// (best vector and value at the uniform belief).
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "plan/alpha_vectors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto policy =
        onral::plan::ParseAlpha(std::string(onral::fuzz::AsText(data, size)), "input.alpha");
    if (policy.num_states > 0 && policy.num_states <= 4096) {
      const std::vector<double> belief(policy.num_states, 1.0 / policy.num_states);
      onral::plan::BestAction(policy, belief);
      onral::plan::PolicyValue(policy, belief);
    }
  } catch (const std::exception&) {
  }
  return 0;
}
