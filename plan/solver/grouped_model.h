// A POMDP as the solver sees it: its states split into the groups that the observations
// reveal, each action's branches per observation within and between groups, and which groups
// hold product beliefs.
#pragma once

#include <functional>
#include <vector>

#include "plan/pomdp.h"
#include "plan/solver.h"
#include "plan/solver/group.h"

namespace onral::plan::solver_internal {

struct GroupedModel {
  std::vector<Group> groups;             // their bounds still empty
  std::vector<int> group_of, local;      // per model state: its group and its index there
  std::vector<std::vector<char>> legal;  // per group and model action: legal in some state
  int root_group = 0;                    // b0's
  std::vector<double> root_belief;       // b0 over the root group's states
  // Per group: N where every belief b0 reaches in it is a product over N bits, else -1. Empty
  // where neither options.tuning.factored_upper_bound nor options.relaxations asked for it.
  std::vector<int> factored_dims;
  double scale = 1;  // max(1, max |R| / (1 - gamma)): the value scale tolerances are relative to
};

// The groups: the finest split where every (group, action, observation) leads into a single
// group (options.exploit_observable; else one group), then the branches, then the product
// groups. `late` is asked every few milliseconds of work: once true, the groups fall back to
// one group of all states and no group is taken as factored (valid, only slower); the
// branches, linear in the model's size, are always built.
GroupedModel BuildGroupedModel(const Pomdp& pomdp, const SolverOptions& options,
                               const std::function<bool()>& late);

}  // namespace onral::plan::solver_internal
