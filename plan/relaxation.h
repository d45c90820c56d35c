#pragma once

#include <memory>
#include <vector>

#include "plan/pomdp.h"

namespace onral::plan {

/// A relaxation of a POMDP whose groups hold product beliefs over {0,1}^N onto a set K of 1
/// to 4 bits (On-RAL: BuildOnralRelaxations(), attributes, pairs, triples, and the model
/// itself where N <= 4). SolvePomdp() checks it against the model (rewards dominated, T and
/// O project exactly, the other bits' likelihood independent of the bits in K) and ignores
/// it when a check fails; then V(b) <= V_K(b_K) (plan/solver/relaxations.cc proves it),
/// bounded above by a 1-D to 4-D grid.
/// The largest relaxation SolvePomdp() bounds by a grid.
inline constexpr int kMaxRelaxationBits = 4;

struct AttributeRelaxation {
  std::shared_ptr<const Pomdp> pomdp;  // every group of 1 or 2^|K| states
  std::vector<int> state_map;          // model state -> relaxation state
  std::vector<int> action_map;         // model action -> relaxation action
  std::vector<int> observation_map;    // model observation -> relaxation observation
};

}  // namespace onral::plan
