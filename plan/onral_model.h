#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "learn/observation_model.h"
#include "plan/itrs_reward.h"
#include "plan/pomdp.h"
#include "plan/relaxation.h"

namespace onral::plan {

/// Options of BuildOnralModel() (docs/design.md, "The On-RAL model"). Defaults follow the design.
struct OnralModelOptions {
  std::vector<std::string> attributes;  // the N queried attributes, N >= 1
  /// Behaviors to use, as named in the observation model; empty: every behavior of the
  /// observation model whose role (look, grasp, lift, ...) is known.
  std::vector<std::string> behaviors;
  std::map<std::string, double> costs;  // seconds per behavior (by its name or its role)
  double discount = 0.99;
  double failure_probability = 0.05;
  double report_reward = 300;
  double illegal_cost_factor = 10;  // an illegal action costs this times report_reward
  ItrsOptions itrs;
  /// Caps each exploratory action's shaping at its cost, so that no action has a positive
  /// reward: the paper's reward admits a loop of actions (a repeatable one such as hold, or
  /// look-grasp-lift-drop) that pays more in alpha * Ent than it costs.
  bool bounded_shaping = false;
  /// P(y) of the initial belief over the 2^N joint values (bit i = attribute i); empty:
  /// uniform. Each entry > 0, summing to 1 within 1e-9.
  std::vector<double> prior;
};

/// The role of a behavior name: CY101's lift_slow, low_drop, crush are lift, drop, press;
/// other names are their own role. Known roles: look push tap poke press grasp lift hold
/// shake lower drop.
std::string BehaviorRole(const std::string& behavior);
bool IsKnownRole(const std::string& role);

/// The largest |alpha| and |beta| of ItrsOptions BuildOnralModel() accepts.
inline constexpr double kMaxItrsWeight = 1e6;

/// CY101 costs in seconds (docs/design.md), keyed by role.
std::map<std::string, double> Cy101Costs();
/// An action_costs.txt: `behavior cost` or `behavior,cost_a,cost_b` (the second column), or the
/// importer's costs.csv (header `behavior,cost`). Each cost finite, >= 0 and at most
/// Pomdp::kMaxRewardMagnitude; each behavior once.
/// @throws onral::InputError naming file:line (or the file, when it holds no cost).
std::map<std::string, double> ReadActionCosts(const std::filesystem::path& path);

/// The POMDP of one query. States x0_<y> .. x4_<y> and term, where <y> has one 0/1 character
/// per queried attribute in query order; actions: the behaviors, then report_<y>;
/// observations z_<y> and none. Illegal actions are masked and, for files, self-loops costing
/// illegal_cost_factor * report_reward.
/// @throws std::invalid_argument naming a missing Theta entry, cost or unknown role, or the
/// field of an option out of range (attributes or behaviors given twice, a cost that is not
/// finite, ITRS weights beyond kMaxItrsWeight).
Pomdp BuildOnralModel(const learn::ObservationModel& theta, const OnralModelOptions& options);

/// Relaxations for SolverOptions::relaxations: one per queried attribute, the model of that
/// attribute alone (same behaviors, costs, failures, discount), each reward the largest of
/// the joint model's rewards that map to it (so with ITRS shaping too, the joint reward is
/// dominated), with the maps from the joint model's states, actions, observations; and with
/// max_subset >= 2 and N >= 2, one per pair of attributes likewise (bounded by a 2-D grid:
/// tight where the other attributes are nearly known); max_subset >= 3 and N >= 3, one per
/// triple (a 3-D grid; from N=4 the pairs ignore two or more uncertain attributes);
/// max_subset >= 4 and N >= 4, one per quadruple (a 4-D grid); in that order, by size, each
/// size in lexicographic order of the attributes. With whole_model and N <= 4 the last is
/// the model itself (all N attributes; added if max_subset < N): its grid bounds the model
/// directly, since every belief in x0..x4 is a product of its marginals. max_subset defaults
/// to 3 because at N = 5 the five quadruples' grids cost more time and memory than they buy.
/// RelaxationsFromNames() of the built model (which keeps its legality mask).
/// @throws as BuildOnralModel().
std::vector<AttributeRelaxation> BuildOnralRelaxations(const learn::ObservationModel& theta,
                                                       const OnralModelOptions& options,
                                                       int max_subset = 3, bool whole_model = true);

/// The same relaxations recovered from a model alone (e.g. a .pomdp file): when its state,
/// action and observation names follow BuildOnralModel()'s layout (x<k>_<bits>, term;
/// behaviors, report_<bits>; z_<bits>, none), each relaxation's T and O are the joint model's
/// summed over the other bits (from one representative state; SolvePomdp() checks that all
/// project alike and ignores a relaxation that does not) and its rewards the largest joint
/// rewards mapping to them; a legality mask (in memory) is projected from the representatives.
/// Any other model: none.
std::vector<AttributeRelaxation> RelaxationsFromNames(const Pomdp& joint, int max_subset = 3,
                                                      bool whole_model = true);

}  // namespace onral::plan
