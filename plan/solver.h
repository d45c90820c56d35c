#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "plan/alpha_vectors.h"
#include "plan/pomdp.h"
#include "plan/relaxation.h"

namespace onral::plan {

/// Where a solve is when it asks SolverOptions::should_stop: setting up (groups, branches,
/// initial bounds), the relaxations' grids, the controller lower bound, the trials, a policy
/// graph pass.
enum class SolverPhase { kSetup, kRelaxations, kController, kTrials, kPolicyGraph };
std::string SolverPhaseName(SolverPhase phase);

/// Options of SolvePomdp(): an anytime point-based solver of the HSVI2 family.
struct SolverOptions {
  double target_gap = 1e-3;   // stop when upper - lower <= target_gap * max(|lower|, |upper|)
  double max_seconds = 10.0;  // anytime: whichever limit comes first, setup included
  long max_iterations = 0;    // trials; 0 = no limit
  /// Asked wherever the solver checks its time limit (in every phase, setup included, every
  /// few milliseconds of work at most; only the branches, linear in the model's size, are
  /// always built), with the phase it is in; once it returns true the
  /// solve ends as at the time limit: every phase keeps what it has (valid bounds) and the
  /// result's termination is kTimeLimit. Not asked again after that. Called from the solver's
  /// worker threads too, so it must be thread-safe. Empty: max_seconds alone. (Like Ceres'
  /// IterationCallback or OMPL's PlannerTerminationCondition: tests stop a solve at a chosen
  /// point instead of a time, so that they do not depend on the machine's speed.)
  std::function<bool(SolverPhase)> should_stop;
  int max_depth = 1000;       // of one trial
  /// Split the states into the finest groups that the observations always reveal (the
  /// fully observable x of On-RAL) and keep beliefs per group; false: one group.
  bool exploit_observable = true;
  /// Groups whose states are {0,1}^N with y static and a product observation likelihood
  /// (On-RAL: O = prod_i Theta_i) keep only product beliefs: their sawtooth is evaluated on
  /// the N marginals (N operations per point instead of 2^N). Detected from the model; other
  /// groups (e.g. Tiger) keep the general sawtooth.
  bool factored_upper_bound = true;
  /// Group sizes 2^N it pays for (measured: for N <= 3 the general sawtooth, which often
  /// rejects a point after one state, is as fast).
  int min_factored_dims = 4, max_factored_dims = 16;
  /// Back up the lower bound on a trial's way down too (always on the way back up).
  bool lower_backup_on_descent = true;
  /// Trials never descend into a branch that returns to the same belief (a failed action
  /// observing none): the node's own backup already accounts for it.
  bool skip_self_loops = true;
  /// Decomposition upper bound: in product groups, min(sawtooth, min over relaxations K of
  /// U_K(marginals of K)), U_K a 1-D to 4-D grid upper bound of relaxation K (computed
  /// first, at most relaxation_seconds_fraction of max_seconds, shared among the
  /// relaxations; the model's own grid and 4-D grids: large_grid_seconds_fraction, beside the
  /// trials under a time limit on two threads). Empty: the plain sawtooth.
  std::vector<AttributeRelaxation> relaxations;
  int relaxation_grid_points = 400;  // per 1-D belief, uniform in log-odds over [-24, 24]
  int pair_grid_points = 100;        // per axis of a pair relaxation's 2-D grid, uniform in
  int triple_grid_points = 60;       // log-odds over [-range, range] (plus 0 and 1); a triple's
  double product_grid_range = 6;     // 3-D grid likewise (docs/plan.md: points and range measured)
  int quad_grid_points = 32;         // a relaxation of 4 bits: a 4-D grid likewise
  /// Threads for the relaxations' grids and the policy graph's vector scans (0: one per
  /// core); the rest of the solve is sequential. Converged grids and the graph are the same
  /// with any thread count.
  int threads = 0;
  /// Product grids back up all vertices at once as tensor products along the axes (a few
  /// passes with 4 entries a row instead of 2^k interpolations of 2^k corners per vertex);
  /// false: vertex by vertex (the same fixed point; kept to test one against the other).
  bool tensor_grid_backups = true;
  double relaxation_seconds_fraction = 0.25;  // grids stop when converged; 0.1 starved them at 10 s (N=4)
  /// The model's own grid (N = 2..4: all of its bits) and any grid of 4 bits may take up to
  /// this fraction instead: the N=4 model's, 32 points per axis, takes about 4.2 s (N=4 after
  /// 10 s: gap 8.2-8.9e-3 against 1.02-1.06e-2 without it; 1.02-1.15e-2 with it under the
  /// 25%; docs/plan.md). Under a time limit only, with two threads or more, these are
  /// computed beside the trials and attached when done.
  double large_grid_seconds_fraction = 0.5;
  /// A trial stops where the bound gap is below trial_gap_fraction * (root gap) / gamma^depth.
  double trial_gap_fraction = 0.5;
  /// Every k-th trial (0: none) follows the lower bound's greedy action, the policy returned,
  /// instead of the upper bound's (needs lower_backup_on_descent). 3 was best at N >= 4 while
  /// the policy graph ran between the trials; with the graph on a thread of its own every
  /// trial is worth more to the upper bound (N=4 after 10 s: gap 1.11e-2 against 1.17e-2;
  /// N=5 after 60 s: 7.0e-2 against 7.6e-2; docs/plan.md).
  int lower_trial_period = 0;
  /// A backup skips the lower bound's scans for an action whose upper bound is below the best
  /// lower value found (actions taken in order of their upper bounds): the same vector, fewer
  /// scans (N=4 after 10 s: gap 1.36e-2 against 1.44e-2).
  bool prune_backup_actions = true;
  /// Lower bound from the returned policy's belief graph: the beliefs the greedy policy of the
  /// vectors reaches from b0 with a discounted probability >= policy_graph_mass (equal beliefs
  /// merged, at most policy_graph_max_nodes), the others valued by their best vector, backed
  /// up deepest first until settled: the vectors of plans as long as the policy's trials.
  /// A pass runs on a copy of the solver, on a thread of its own when `threads` allows two,
  /// beside the trials, and its vectors are merged when it ends. With max_iterations > 0 the
  /// passes start after the trials k, k * growth, k * growth^2, ... (k =
  /// policy_graph_iteration; 0: never) and are merged at the next of them (by trial count, not
  /// time: the same result on any thread count); with a time limit only, from trial k on, one
  /// pass after the other. Measured at N=4 after 10 s: lower 228.2 -> 232.3 when it came, 2.5x
  /// the trials when it moved to its own thread (docs/plan.md).
  long policy_graph_iteration = 64;
  double policy_graph_growth = 1.25;
  double policy_graph_mass = 1e-4;
  long policy_graph_max_nodes = 200000;
  /// Graph nodes of at least this discounted mass also expand the action of a full backup at
  /// their belief where it differs from their best vector's, and keep the better plan. Above
  /// 1: never. With the graph beside the trials, 6e-3 rather than 1e-3 (N=4 after 10 s: gap
  /// 1.06-1.08e-2 against 1.10-1.15e-2; flat from 3e-3 to 2e-2; docs/plan.md).
  double policy_graph_lookahead_mass = 6e-3;
  /// Where the controller lower bound's vectors are in (below): in its product groups the
  /// graph's beliefs other than b0 snap to the nearest point of a lattice in each bit's
  /// log-odds, policy_graph_quantum apart (0: no snapping), so that nearly equal beliefs share
  /// a node, and its passes go down to a discounted probability of policy_graph_controller_mass
  /// instead of policy_graph_mass. A node's plan is still exact (its action, then its
  /// children's plans), so every vector stays valid. Why: the controller values the leaves
  /// better than the vectors of other beliefs, and a deeper graph makes plans from it; snapped,
  /// the deeper graph has fewer nodes. Measured (N=5, 60 s): the real CY101 query to 1e-2 in
  /// 56 s (1.02e-2 after 60 s before), the bench model's lower bound 223.2 against 222.6
  /// (docs/plan.md).
  double policy_graph_quantum = 0.25;
  double policy_graph_controller_mass = 3e-5;
  /// Lower bound of models whose groups hold product beliefs over at least controller_min_dims
  /// bits (On-RAL with N >= 5, where the policy graph's leaves keep most of the mass): a
  /// finite-state controller whose nodes are the vertices of a grid in each bit's log-odds
  /// (controller_grid_points per axis, controller_spacing apart, 0 among them) in every such
  /// group. A node's plan: an action, then per observation the plan of the vertex nearest the
  /// posterior of the node's belief; value iteration over all nodes at once (each node takes
  /// the best plan at its own belief given its successors') until the values hardly rise
  /// (1e-6 * scale), at most controller_seconds_fraction of max_seconds; one that has not
  /// settled by then (a rise above 1e-4 * scale) is dropped. Every node's vector is the value
  /// of a plan, so a valid lower bound everywhere. The nodes the controller reaches from b0
  /// with a discounted probability of at least controller_export_mass (at most
  /// controller_max_vectors, the most probable first) join the vectors. 0 points: off.
  /// Measured on the bench's N=5 model: 221.05 at b0 from the controller (its 15 s share of a
  /// 60 s solve, on two cores), 222.5 after 60 s where trials and graph alone gave 214.8; the
  /// spacing matters (1.1: 210.6, 1.4-1.6: 220-221.4, 1.9: 213.5; docs/plan.md).
  int controller_grid_points = 9;
  double controller_spacing = 1.5;
  int controller_min_dims = 5;
  double controller_seconds_fraction = 0.25;
  double controller_export_mass = 1e-6;
  long controller_max_vectors = 30000;
  /// Entries (rounded up to a power of two; 0: off) of a cache of the best vector at the
  /// beliefs scanned before (keyed by a hash of the belief's bits): a belief seen again scans
  /// only the vectors added since. The same vectors as a full scan (the first of equals), so
  /// the bounds do not depend on it; 32 bytes an entry. The policy graph's passes keep one of
  /// their own (at most 2^18 entries), handed from pass to pass.
  long scan_cache_entries = 1L << 20;

  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

enum class Termination { kConverged, kTimeLimit, kIterationLimit };
std::string TerminationName(Termination termination);

/// Bounds of V(b0) after an iteration (one trial), for progress callbacks.
struct SolverProgress {
  long iteration = 0;
  double lower_bound = 0, upper_bound = 0;
  double gap = 0;  // relative, as in SolverOptions::target_gap
  int num_vectors = 0, num_belief_points = 0;
  int num_relaxations_used = 0;  // grids attached so far (those beside the trials when done)
  double seconds = 0;
};
using SolverCallback = std::function<void(const SolverProgress&)>;

struct SolverResult {
  AlphaVectors policy;  // the lower bound; its greedy policy achieves at least lower_bound
  Termination termination = Termination::kIterationLimit;
  double lower_bound = 0, upper_bound = 0;
  double gap = 0;  // relative
  int num_vectors = 0, num_belief_points = 0, num_groups = 0;
  int num_factored_groups = 0;  // groups whose beliefs are products over {0,1}^N
  int num_decomposed_groups = 0;  // groups bounded by the relaxations too
  int num_relaxations_used = 0;   // relaxations that passed the checks
  long controller_vectors = 0;    // vectors the controller lower bound added (0: not run, dropped)
  long iterations = 0;
  double seconds = 0;
  std::string message;  // one readable line
};

/// Solves for the initial belief. Lower bound: alpha vectors initialised from blind policies,
/// improved by point-based backups with pointwise-dominance pruning. Upper bound: the fast
/// informed bound at the corners, then sawtooth interpolation over the visited beliefs. Trials
/// follow the upper bound's greedy action and the observation of largest weighted excess gap.
/// Bounds only improve; every reported bound is valid. Legality masks are respected.
/// @throws std::invalid_argument for discount 1 or bad options.
SolverResult SolvePomdp(const Pomdp& pomdp, const SolverOptions& options = {},
                        const SolverCallback& callback = {});

}  // namespace onral::plan
