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

/// Options of SolvePomdp(): an anytime point-based solver of the HSVI2 family. Times are in
/// seconds; a "fraction" is of max_seconds; a "mass" is a discounted probability of reaching a
/// belief from b0. The fields a caller sets come first; `tuning` holds the parts' own knobs.
/// docs/notes/solver.md has the measurements behind the defaults.
struct SolverOptions {
  // Stopping.
  double target_gap = 1e-3;   // stop when upper - lower <= target_gap * max(|lower|, |upper|); >= 0
  double max_seconds = 10.0;  // anytime: whichever limit comes first, setup included; > 0
  long max_iterations = 0;    // trials; 0 = no limit; >= 0
  /// Asked wherever the solver checks its time limit (in every phase, setup included, every
  /// few milliseconds of work at most; only the branches, linear in the model's size, are
  /// always built), with the phase it is in; once it returns true the solve ends as at the
  /// time limit: every phase keeps what it has (valid bounds) and the result's termination is
  /// kTimeLimit. Not asked again after that. Called from the solver's worker threads too, so
  /// it must be thread-safe. Empty: max_seconds alone. (Like Ceres' IterationCallback or OMPL's
  /// PlannerTerminationCondition: tests stop a solve at a chosen point instead of a time, so
  /// that they do not depend on the machine's speed.)
  std::function<bool(SolverPhase)> should_stop;
  int max_depth = 1000;  // of one trial, and of a policy graph pass; >= 1

  /// Threads for the relaxations' grids, the controller and the policy graph's vector scans
  /// (0: one per core; >= 0); with two or more, the policy graph passes and the large grids run
  /// beside the trials. Converged grids and the graph are the same with any thread count.
  int threads = 0;

  // The model's structure.
  /// In product groups, min(sawtooth, min over relaxations K of U_K(marginals of K)), U_K a
  /// 1-D to 4-D grid upper bound of relaxation K, computed before the trials within
  /// tuning.relaxation_seconds_fraction, shared among the relaxations. Empty: the plain
  /// sawtooth.
  std::vector<AttributeRelaxation> relaxations;
  /// Split the states into the finest groups that the observations always reveal (the
  /// fully observable x of On-RAL) and keep beliefs per group; false: one group.
  bool exploit_observable = true;

  /// The parts' knobs, for solver development: the defaults are the measured best, and a
  /// caller needs none of them to get valid bounds or to stop where it wants.
  struct Tuning {
    // Product groups.
    /// Groups whose states are {0,1}^N with y static and a product observation likelihood
    /// (On-RAL: O = prod_i Theta_i) keep only product beliefs: their sawtooth is evaluated on
    /// the N marginals (N operations per point instead of 2^N). Detected from the model; other
    /// groups (e.g. Tiger) keep the general sawtooth.
    bool factored_upper_bound = true;
    /// The group sizes 2^N, N in [min_factored_dims, max_factored_dims], that get the factored
    /// sawtooth (1 <= min <= max): for small N the general sawtooth, which often rejects a
    /// point after one state, is as fast.
    int min_factored_dims = 4, max_factored_dims = 16;

    // Trials.
    /// Back up the lower bound on a trial's way down too (always on the way back up).
    bool lower_backup_on_descent = true;
    /// Trials never descend into a branch that returns to the same belief (a failed action
    /// observing none): the node's own backup already accounts for it.
    bool skip_self_loops = true;
    /// A trial stops where the bound gap is below trial_gap_fraction * (root gap) /
    /// gamma^depth; in (0, 1).
    double trial_gap_fraction = 0.5;
    /// Every k-th trial (0: none) follows the lower bound's greedy action, the policy returned,
    /// instead of the upper bound's (needs lower_backup_on_descent), so that the policy's own
    /// beliefs get backed up. Off by default: with the policy graph beside the trials every
    /// trial is worth more to the upper bound. >= 0.
    int lower_trial_period = 0;
    /// A backup skips the lower bound's scans for an action whose upper bound is below the
    /// best lower value found (actions taken in order of their upper bounds): the same vector,
    /// fewer scans.
    bool prune_backup_actions = true;

    // Decomposition upper bound (SolverOptions::relaxations).
    int relaxation_grid_points = 400;  // per 1-D belief, uniform in log-odds over [-24, 24]; >= 2
    /// Points per axis of a relaxation's 2-D (pair), 3-D (triple) and 4-D (quad) grid, uniform
    /// in log-odds over [-product_grid_range, product_grid_range], plus 0 and 1; each >= 2.
    /// Finer grids are tighter but cost points^k vertices a sweep.
    int pair_grid_points = 100;
    int triple_grid_points = 60;
    double product_grid_range = 6;  // > 0
    int quad_grid_points = 32;
    /// Product grids back up all vertices at once as tensor products along the axes (a few
    /// passes with 4 entries a row instead of 2^k interpolations of 2^k corners per vertex);
    /// false: vertex by vertex (the same fixed point; kept to test one against the other).
    bool tensor_grid_backups = true;
    /// The relaxations' grids' share of max_seconds, in [0, 1): they stop when converged or at
    /// the end of it (each iterate is a valid bound).
    double relaxation_seconds_fraction = 0.25;
    /// The share, in [0, 1), that the model's own grid (N = 2..4: all of its bits) and any
    /// grid of 4 bits may take instead: they are the tightest and the slowest. Under a time
    /// limit only, with two threads or more, they are computed beside the trials and attached
    /// when done, so that an easy model does not wait for them.
    double large_grid_seconds_fraction = 0.5;

    // Policy graph lower bound.
    /// The beliefs the greedy policy of the vectors reaches from b0 with a mass >=
    /// policy_graph_mass (in (0, 1]; equal beliefs merged, at most policy_graph_max_nodes >=
    /// 1), the others valued by their best vector, backed up deepest first until settled: the
    /// vectors of plans as long as the policy's trials. A pass runs on a copy of the solver, on
    /// a thread of its own when `threads` allows two, beside the trials, and its vectors are
    /// merged when it ends. With max_iterations > 0 the passes start after the trials k, k *
    /// growth, k * growth^2, ... (k = policy_graph_iteration >= 0, 0: never; growth >= 1) and
    /// are merged at the next of them (by trial count, not time: the same result on any thread
    /// count); with a time limit only, from trial k on, one pass after the other.
    long policy_graph_iteration = 64;
    double policy_graph_growth = 1.25;
    double policy_graph_mass = 1e-4;
    long policy_graph_max_nodes = 200000;
    /// Graph nodes of at least this mass (>= 0; above 1: never) also expand the action of a
    /// full backup at their belief where it differs from their best vector's, and keep the
    /// better plan: one step of lookahead where it matters most.
    double policy_graph_lookahead_mass = 6e-3;
    /// Once the controller lower bound's vectors are in (below): in its product groups the
    /// graph's beliefs other than b0 snap to the nearest point of a lattice in each bit's
    /// log-odds, policy_graph_quantum apart (in [0, 10]; 0: no snapping), so that nearly equal
    /// beliefs share a node, and its passes go down to a mass of policy_graph_controller_mass
    /// (in (0, 1]) instead of policy_graph_mass. A node's plan is still exact (its action, then
    /// its children's plans), so every vector stays valid. Why: the controller values the
    /// leaves better than the vectors of other beliefs, and a deeper graph makes plans from it;
    /// snapped, the deeper graph has fewer nodes.
    double policy_graph_quantum = 0.25;
    double policy_graph_controller_mass = 3e-5;

    // Controller lower bound.
    /// For models whose groups hold product beliefs over at least controller_min_dims (>= 1)
    /// bits (On-RAL with N >= 5, where the policy graph's leaves keep most of the mass): a
    /// finite-state controller whose nodes are the vertices of a grid in each bit's log-odds
    /// (controller_grid_points per axis, 0 or odd and >= 3; controller_spacing > 0 apart, 0
    /// among them) in every such group. A node's plan: an action, then per observation the plan
    /// of the vertex nearest the posterior of the node's belief; value iteration over all nodes
    /// at once until the values hardly rise (1e-6 * scale), at most controller_seconds_fraction
    /// (in (0, 1]) of max_seconds; one that has not settled by then (a rise above 1e-4 * scale)
    /// is dropped. Every node's vector is the value of a plan, so a valid lower bound
    /// everywhere. The nodes the controller reaches from b0 with a mass of at least
    /// controller_export_mass (in (0, 1]; at most controller_max_vectors >= 1, the most
    /// probable first) join the vectors. 0 points: off. The spacing matters: too fine and the
    /// posteriors stay on their vertex, too coarse and the plans are crude.
    int controller_grid_points = 9;
    double controller_spacing = 1.5;
    int controller_min_dims = 5;
    double controller_seconds_fraction = 0.25;
    double controller_export_mass = 1e-6;
    long controller_max_vectors = 30000;

    /// Entries (rounded up to a power of two; 0: off; >= 0) of a cache of the best vector at
    /// the beliefs scanned before (keyed by a hash of the belief's bits): a belief seen again
    /// scans only the vectors added since. The same vectors as a full scan (the first of
    /// equals), so the bounds do not depend on it; 32 bytes an entry. The policy graph's
    /// passes keep one of their own (at most 2^18 entries), handed from pass to pass.
    long scan_cache_entries = 1L << 20;
  };
  Tuning tuning;

  /// @throws std::invalid_argument naming the field as a caller spells it
  /// ("SolverOptions::tuning.pair_grid_points must be >= 2").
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
  int num_factored_groups = 0;    // groups whose beliefs are products over {0,1}^N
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
