// The Solver behind SolvePomdp() (plan/solver.h is the interface): it keeps the grouped model
// and per group the bounds, and runs the trials. Its parts own their data in their own units:
// grouped_model.h (groups, branches, product groups), vector_store.h (lower bound),
// sawtooth.h (upper bound), scan_cache.h, grid_bounds.h (the relaxations' grids), kernels.h
// (inner loops), background_pass.h, controller.h and policy_graph.h (lower bounds). Its
// methods by step: initial_bounds.cc, backups.cc, trial.cc, relaxation_bound.cc (the
// decomposition upper bound), graph_pass.cc (the policy graph passes beside the trials),
// solver.cc (Run() and the result). Internal: not installed.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/parallel.h"
#include "plan/solver.h"
#include "plan/solver/background_pass.h"
#include "plan/solver/controller.h"
#include "plan/solver/grid_bounds.h"
#include "plan/solver/grouped_model.h"
#include "plan/solver/kernels.h"
#include "plan/solver/policy_graph.h"
#include "plan/solver/sawtooth.h"
#include "plan/solver/scan_cache.h"
#include "plan/solver/vector_store.h"

namespace onral::plan::solver_internal {

// SolverOptions::should_stop and whether it said so, shared by a solver, its policy graph
// copies and its relaxations' sub-solvers: one stop ends them all.
struct StopState {
  std::function<bool(SolverPhase)> should_stop;
  std::atomic<bool> stopped{false};
};

// (up - lo) / max(|lo|, |up|): the gap SolverOptions::target_gap is about.
inline double RelativeGap(double lo, double up) {
  double denominator = std::max(std::abs(lo), std::abs(up));
  return denominator > 0 ? (up - lo) / denominator : 0.0;
}

class Solver {
 public:
  // The time limit counts from here: setting up the groups is part of the solve. A
  // relaxation's sub-solver shares its parent's `stop` and asks it in `phase`.
  Solver(const Pomdp& pomdp, const SolverOptions& options,
         std::shared_ptr<StopState> stop = nullptr, SolverPhase phase = SolverPhase::kSetup)
      : pomdp_(pomdp), options_(options), phase_(phase), stop_state_(std::move(stop)) {
    if (!stop_state_) {
      stop_state_ = std::make_shared<StopState>();
      stop_state_->should_stop = options_.should_stop;
    }
    start_ = Clock::now();
    deadline_ = start_ + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(options_.max_seconds));
    gamma_ = pomdp.discount();
    GroupedModel model = BuildGroupedModel(pomdp_, options_, [this] { return Late(deadline_); });
    groups_ = std::move(model.groups);
    group_of_ = std::move(model.group_of);
    local_ = std::move(model.local);
    group_legal_ = std::move(model.legal);
    root_group_ = model.root_group;
    root_belief_ = std::move(model.root_belief);
    factored_dims_ = std::move(model.factored_dims);
    scale_ = model.scale;
  }

  SolverResult Run(const SolverCallback& callback);

 private:
  bool GroupLegal(int s, int a) const { return group_legal_[group_of_[s]][a] != 0; }
  std::vector<char> AbsorbingStates() const;
  void InitLower();
  void InitUpper();
  // InitUpper()'s steps (initial_bounds.cc).
  std::vector<double> MdpUpperBound(WorkMeter* meter, bool* late) const;
  std::vector<std::vector<std::vector<double>>> FastInformedBound(const std::vector<double>& v,
                                                                  WorkMeter* meter,
                                                                  bool* late) const;
  // What a relaxation adds to the product groups (AttachRelaxation()).
  struct RelaxationTerms {
    bool single = false;
    std::vector<char> has_term;
    std::vector<DecompositionTerm> terms;
    std::vector<SubsetTerm> subset_terms;
  };
  // Checks relaxation `index` against the model and computes its grid bound within its share
  // of the time to `deadline`: 1 / `remaining`, the relaxations still to prepare per thread,
  // this one included (the model's own grid or one of 4 bits: all of the time to
  // `large_deadline`); false when a check fails. Reads the model and writes only the
  // relaxation's own grid, so relaxations can be prepared on several threads. With `defer`,
  // those large grids are not computed: *deferred is set and false returned. The grids'
  // sweeps stop early where `cancel` is set.
  bool PrepareRelaxation(int index, int remaining, Clock::time_point deadline,
                         Clock::time_point large_deadline, RelaxationTerms* out, bool defer = false,
                         bool* deferred = nullptr, const std::atomic<bool>* cancel = nullptr);
  // PrepareRelaxation()'s checks (relaxation_bound.cc states them and proves the bound).
  bool MapsFit(const AttributeRelaxation& r) const;
  bool ProjectsExactly(const AttributeRelaxation& r, const Solver& sub,
                       Clock::time_point deadline) const;
  bool ProjectsGroups(int index, const AttributeRelaxation& r, const Solver& sub, bool single,
                      int largest, RelaxationTerms* out) const;
  void AttachRelaxation(RelaxationTerms& prepared);

  // VectorStore::Best() at many beliefs (belief j in group group_of(ids[j])), in chunks side
  // by side on options_.threads, each chunk group by group in batches (VectorStore::BestAt()),
  // beliefs the scan cache has scanning only the newer vectors: the same best vectors and
  // values as one by one, on any thread count. The cache is written after the chunks, in
  // order. False when the deadline passed before every chunk was done (the values are then
  // incomplete).
  template <typename GroupOf>
  bool ScanBeliefs(const std::vector<int>& ids, const std::vector<const double*>& at,
                   std::vector<int>* best, std::vector<double>* value, GroupOf group_of,
                   Clock::time_point deadline = Clock::time_point::max()) {
    best->assign(ids.size(), 0);
    value->assign(ids.size(), -std::numeric_limits<double>::infinity());
    std::vector<std::uint64_t> keys(ids.size(), 0);
    std::vector<char> remember(ids.size(), 0);
    constexpr std::size_t kChunk = 256;
    std::atomic<bool> late{false};
    RunParallel((ids.size() + kChunk - 1) / kChunk, options_.threads, [&](std::size_t chunk) {
      if (late || Late(deadline)) {
        late = true;
        return;
      }
      const std::size_t begin = chunk * kChunk, end = std::min(ids.size(), begin + kChunk);
      std::vector<int> groups(end - begin);
      for (std::size_t j = begin; j < end; ++j) groups[j - begin] = group_of(ids[j]);
      std::vector<std::size_t> scanned;
      ScanCache::Scratch scratch;
      cache_.Scan(at.data() + begin, groups.data(), end - begin, best->data() + begin,
                  value->data() + begin, keys.data() + begin, &scanned, &scratch, StoreOf{this});
      for (std::size_t u : scanned) remember[begin + u] = 1;
    });
    if (late) return false;
    for (std::size_t j = 0; j < ids.size(); ++j) {
      if (remember[j]) Remember(group_of(ids[j]), keys[j], (*best)[j], (*value)[j]);
    }
    return true;
  }
  void Remember(int gi, std::uint64_t key, int best, double value) {
    cache_.Remember(groups_[gi].lower, key, best, value);
  }
  // A group's vectors, for the scan cache.
  struct StoreOf {
    const Solver* solver;
    const VectorStore& operator()(int gi) const { return solver->groups_[gi].lower; }
  };
  // Past the deadline, or told to stop (a policy graph pass whose solve ended early, or
  // SolverOptions::should_stop).
  bool Late(Clock::time_point deadline) const {
    return Clock::now() >= deadline || (stop_ && *stop_) || StopRequested();
  }
  // SolverOptions::should_stop said so, now or before (then it is not asked again).
  bool StopRequested() const {
    if (stop_state_->stopped.load(std::memory_order_relaxed)) return true;
    if (!stop_state_->should_stop || !stop_state_->should_stop(phase_)) return false;
    stop_state_->stopped = true;
    return true;
  }
  // The scan cache's Scan(), then the scanned beliefs remembered.
  void BestVectorsCached(const double* const* at, const int* group, std::size_t count, int* best,
                         double* value) {
    cache_keys_.resize(count);
    cache_.Scan(at, group, count, best, value, cache_keys_.data(), &cache_scanned_, &cache_scratch_,
                StoreOf{this});
    for (std::size_t u : cache_scanned_) Remember(group[u], cache_keys_[u], best[u], value[u]);
  }
  // Lower() through the cache.
  double LowerCached(int gi, const double* b) {
    const Group& g = groups_[gi];
    if (g.lower.count() == 0) return -std::numeric_limits<double>::infinity();
    const std::uint64_t key = BeliefKey(gi, b, g.size());
    int best = 0;
    double value = 0;
    if (cache_.CachedBest(g.lower, key, b, &best, &value)) return value;
    value = g.lower.Best(b, &best);
    Remember(gi, key, best, value);
    return value;
  }
  // The lower bound at b; with `best`, also the best vector.
  double Lower(const Group& g, const double* b, int* best = nullptr) const {
    int best_k = 0;
    const double value = g.lower.Best(b, &best_k);
    if (best) *best = best_k;
    return value;
  }
  // Marginals p_i = P(bit i of the local state) of b, into g.marginals; returns sum(b).
  double Marginals(const Group& g, const double* b) const {
    double* p = const_cast<double*>(g.marginals.data());
    return ProductMarginals(b, g.size(), static_cast<int>(g.marginals.size()), p);
  }
  // Upper bound; b may be unnormalized (the bound is homogeneous of degree 1). The
  // decomposition bound (N grid lookups) comes first: the sawtooth then only has to beat it,
  // and its points, kept in increasing order of delta, are scanned only while they can.
  double Upper(const Group& g, const double* b) const {
    const int n = g.size();
    double mass = 0;
    if (g.upper.factored() || !g.decomposition.empty()) {
      mass = Marginals(g, b);
    } else {
      for (int i = 0; i < n; ++i) mass += b[i];
    }
    if (mass <= 0) return 0.0;
    double decomposition = std::numeric_limits<double>::infinity();
    // Per bit of the local state: P(1) and its log-odds, and both for the complement.
    const int dims = static_cast<int>(g.marginals.size());
    double* odds = odds_.data();  // p, lo, 1 - p, -lo per bit
    for (int i = 0; i < dims; ++i) {
      const double p = g.marginals[i];
      const double lo = p > 0 && p < 1 ? std::log(p / (1 - p)) : 0.0;
      odds[4 * i] = p;
      odds[4 * i + 1] = lo;
      odds[4 * i + 2] = 1 - p;
      odds[4 * i + 3] = -lo;
    }
    for (const DecompositionTerm& term : g.decomposition) {
      const double* o = odds + 4 * term.bit + (term.local0 == 0 ? 0 : 2);
      decomposition = std::min(decomposition,
                               (*grids_)[term.relaxation].EvalOdds(term.group, mass, o[0], o[1]));
    }
    for (const SubsetTerm& term : g.subsets) {
      const ProductGrid& grid = (*product_grids_)[term.relaxation];
      double u;
      if (term.by_bits) {
        double p[kMaxGridDims], lo[kMaxGridDims];
        for (int d = 0; d < static_cast<int>(term.axis_bit.size()); ++d) {
          const double* o = odds + 4 * term.axis_bit[d] + (term.axis_flip[d] ? 2 : 0);
          p[d] = o[0];
          lo[d] = o[1];
        }
        u = grid.EvalOdds(term.group, mass, p, lo);
      } else {
        std::vector<double>& c = projection_;
        c.assign(term.size, 0.0);
        for (int y = 0; y < n; ++y) c[term.local[y]] += b[y];
        u = grid.Eval(term.group, c.data());
      }
      decomposition = std::min(decomposition, u);
    }
    const double base = Dot(g.upper.corner().data(), b, n);
    const double start = std::min(0.0, decomposition - base);
    const double excess = g.upper.Excess(b, g.marginals.data(), mass, start);
    return std::min(base + excess, decomposition);
  }
  struct Backup {
    double lower = -std::numeric_limits<double>::infinity();
    double upper = -std::numeric_limits<double>::infinity();
    int upper_action = 0;  // index into group.actions
    int lower_action = 0;  // index into group.actions
    std::vector<double> alpha;
    int alpha_action = 0;
    // False where the deadline cut the upper bound's pass short: `upper` is then no bound and
    // there is no vector (a cut in the lower bound's pass only leaves actions out: its vector
    // is still a plan's).
    bool complete = true;
  };
  // What UpperBackup() leaves for LowerBackup(): every branch's unnormalised successor (action
  // k's branches from action_first_branch[k], branch c's at taus[branch_offset[c]]), whether it
  // can happen, each action's upper value; and LowerBackup()'s batches of successors to scan.
  struct BackupScratch {
    std::vector<double> taus, action_upper, batch_value;
    std::vector<std::size_t> branch_offset;
    std::vector<int> branch_best, branch_live, batch_best, batch_group, batch_branch;
    std::vector<int> action_order, action_first_branch;
    std::vector<const double*> batch;
  };
  // with_lower = false: the upper bound only (no alpha vector), for choosing a trial's action.
  Backup DoBackup(int gi, const std::vector<double>& b, bool with_lower = true);
  // DoBackup()'s passes (backups.cc).
  bool UpperBackup(int gi, const std::vector<double>& b, WorkMeter* meter, Backup* result);
  void LowerBackup(int gi, const std::vector<double>& b, WorkMeter* meter, Backup* result);
  // Adds the backup's vector and upper value where they improve the bounds at b; returns the
  // lower bound at b after.
  double Update(int gi, const std::vector<double>& b, const Backup& backup);
  void PruneUnused();

  // Run()'s steps and what they share.
  // The grids of 4 bits and the model's own, computed beside the trials (PrepareRelaxations()).
  struct LateGrids {
    std::vector<int> indices;
    std::vector<RelaxationTerms> prepared;
    std::vector<char> ok;
    BackgroundPass pass;  // last: the solve ended first, stopped before the rest goes
  };
  // A policy graph pass on a copy of the solver (StartGraphPass()).
  struct GraphPass {
    double min_mass = 0;
    double seconds = 0;  // the pass's time
    std::unique_ptr<Solver> copy;
    std::vector<long> serials;  // per group: the copy's vectors below these are the snapshot's
    BackgroundPass pass;        // last: not merged (an exception), stopped before the copy goes
  };
  struct RunState {
    const SolverCallback* callback = nullptr;
    bool concurrent = false;      // two threads or more: passes beside the trials
    bool free_running = false;    // concurrent under a time limit only
    long iteration = 0;           // trials so far
    double lower = 0, upper = 0;  // the bounds at b0 reported so far
    Termination termination = Termination::kIterationLimit;
    SolverResult result;  // filled as the steps go
    LateGrids late_grids;
    std::unique_ptr<GraphPass> graph;  // the pass under way
    ScanCache graph_cache;             // handed from pass to pass
    double last_pass_seconds = 0;
    long next_graph = 0;  // with an iteration limit: the trial of the next pass
  };
  double Elapsed() const;  // since construction
  // The relaxations checked and their grids computed (or started beside the trials).
  void PrepareRelaxations(RunState* run);
  void AttachLateGrids(RunState* run);
  void RunController(RunState* run);
  void CountGroups(SolverResult* result) const;
  void CountVectorsAndPoints(int* vectors, int* points) const;
  // The gap, the time or the trial limit: sets run->termination.
  bool Ends(RunState* run);
  // The bounds now, to the callback: after every trial, and where a grid or a graph pass
  // merged between trials or at the end moved them (so that the last report is the result's).
  void Report(const RunState& run) const;
  struct TrialNode {
    int group;
    std::vector<double> belief;
  };
  void RunTrial(long iteration, double lower, double upper);
  TrialNode ChooseChild(const TrialNode& node, const GroupAction& ga, double threshold);
  void ScheduleGraphPass(RunState* run);
  void StartGraphPass(RunState* run);
  void FinishGraphPass(RunState* run);
  void MergeGraphVectors(const Solver& copy, const std::vector<long>& serials);
  void MergeLastGraphPass(RunState* run);
  AlphaVectors Policy() const;
  SolverResult Result(RunState* run) const;
  // What the lower-bound passes read of this solver.
  SolverView View();
  // One policy graph pass on this solver (PolicyGraphBound;
  // SolverOptions::tuning.policy_graph_mass).
  void EvaluatePolicyGraph(double min_mass, long max_nodes, Clock::time_point deadline);

  const Pomdp& pomdp_;
  SolverOptions options_;
  SolverPhase phase_ = SolverPhase::kSetup;  // what StopRequested() tells should_stop
  std::shared_ptr<StopState> stop_state_;
  Clock::time_point start_, deadline_;  // the solve's start (construction) and time limit
  double gamma_ = 0.95;
  double scale_ = 1;
  std::vector<int> group_of_, local_;
  std::vector<Group> groups_;
  std::vector<std::vector<char>> group_legal_;
  int root_group_ = 0;
  std::vector<int> factored_dims_;  // per group: N when its beliefs are products, else -1
  // The controller's vectors are in: the policy graph snaps beliefs and goes deeper
  // (SolverOptions::tuning.policy_graph_quantum).
  bool graph_quantized_ = false;
  // Per relaxation (unused ones stay empty); set up once, then only read, so a copy of the
  // solver (a policy graph pass's) shares them.
  std::shared_ptr<std::vector<GridBound>> grids_ = std::make_shared<std::vector<GridBound>>();
  std::shared_ptr<std::vector<ProductGrid>> product_grids_ =
      std::make_shared<std::vector<ProductGrid>>();
  mutable std::vector<double> projection_;  // scratch of Upper()
  mutable std::vector<double> odds_;        // scratch of Upper(): 4 per bit
  std::vector<double> root_belief_;
  BackupScratch scratch_;
  ScanCache cache_;
  const std::atomic<bool>* stop_ = nullptr;  // a graph copy's: its GraphPass's stop flag
  // Product grids stop where no value fell by more than this times scale_ in a sweep; a
  // relaxation's sub-solver gets it from Run() (kTimeLimitedGridTolerance under a time limit
  // only).
  double grid_tolerance_ = 1e-8;
  // Scratch of BestVectorsCached().
  std::vector<std::uint64_t> cache_keys_;
  std::vector<std::size_t> cache_scanned_;
  ScanCache::Scratch cache_scratch_;
};

}  // namespace onral::plan::solver_internal
