// What the solver's lower-bound passes (controller.h, policy_graph.h) read of a solve, all of it
// borrowed for the pass's length. Internal: not installed.
#pragma once

#include <functional>
#include <vector>

#include "plan/solver.h"
#include "plan/solver/group.h"

namespace onral::plan::solver_internal {

struct SolverView {
  std::vector<Group>* groups = nullptr;             // with their lower-bound vectors
  const std::vector<int>* factored_dims = nullptr;  // per group: N of a product group, else -1
  int root_group = 0;
  const std::vector<double>* root_belief = nullptr;  // b0 in its group's local states
  double gamma = 0.95;
  double scale = 1;  // the model's value scale (tolerances are relative to it)
  const SolverOptions* options = nullptr;
  std::function<bool(Clock::time_point)> late;  // past this deadline or told to stop
};

}  // namespace onral::plan::solver_internal
