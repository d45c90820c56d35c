#pragma once

// The On-RAL models of plan_solver_bench, shared with the solver's golden test: N queried
// attributes, ten behaviors with CY101's costs, rewards +-300, Theta's diagonals drawn with a
// fixed seed in [0.55, 0.95].

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "plan/onral_model.h"
#include "plan/solver.h"

namespace onral::bench {

struct BenchModel {
  plan::Pomdp pomdp;
  std::vector<plan::AttributeRelaxation> relaxations;  // up to `subset` bits, the model's own grid
  std::vector<plan::AttributeRelaxation> pairs;        // at most pairs: the previous algorithm's
  std::vector<plan::AttributeRelaxation> parts;  // up to triples, without the model's own grid
};

/// The first n + skip attributes of the seed's draws, without the first `skip` of them;
/// fixed_diagonal > 0 gives every (attribute, behavior) that diagonal instead.
inline BenchModel MakeBenchModel(int n, std::uint64_t seed, double fixed_diagonal = 0, int skip = 0,
                                 int subset = 3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> diagonal(0.55, 0.95);
  const std::vector<std::string> behaviors = {"look", "grasp", "lift", "hold", "shake",
                                              "drop", "push",  "tap",  "poke", "press"};
  learn::ObservationModel theta;
  plan::OnralModelOptions options;
  for (int i = 0; i < n + skip; ++i) {
    if (i >= skip) options.attributes.push_back("attribute" + std::to_string(i));
    for (const auto& b : behaviors) {
      double d = diagonal(rng);
      if (fixed_diagonal > 0) d = fixed_diagonal;
      if (i < skip) continue;
      learn::ObservationModelEntry e;
      e.attribute = options.attributes.back();
      e.behavior = b;
      e.tp = e.tn = 100 * d;
      e.fp = e.fn = 100 * (1 - d);
      theta.entries.push_back(e);
    }
  }
  options.costs = plan::Cy101Costs();
  // The previous algorithm had no grid of the model itself (all n bits).
  return {plan::BuildOnralModel(theta, options),
          plan::BuildOnralRelaxations(theta, options, subset),
          plan::BuildOnralRelaxations(theta, options, std::clamp(n - 1, 1, 2), false),
          plan::BuildOnralRelaxations(theta, options, std::clamp(n - 1, 1, 3), false)};
}

}  // namespace onral::bench
