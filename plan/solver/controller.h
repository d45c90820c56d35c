// The controller lower bound of product groups (SolverOptions::tuning.controller_grid_points):
// a finite-state controller on a grid of beliefs, solved by value iteration; its nodes that b0
// reaches with enough probability become lower-bound vectors. Internal: not installed.
#pragma once

#include <functional>
#include <utility>
#include <vector>

#include "plan/solver.h"
#include "plan/solver/group.h"
#include "plan/solver/solver_view.h"

namespace onral::plan::solver_internal {

// One vector of the controller for a group's lower bound.
struct ControllerVector {
  int group = 0;
  int action = 0;
  std::vector<double> values;
};

// The controller's grid and its nodes' plans: per product group the vertices of a grid in each
// bit's log-odds (G points per axis, `spacing` apart, 0 among them; vertex v's digit on axis i
// is (v / stride[i]) % G), the vertices b0 reaches, and per vertex a vector and its plan.
struct ControllerGrid {
  static constexpr int kMaxDims = 22;  // Belief()'s array; the vertex limit allows 13
  int G = 0, D = 0, n = 0;             // points per axis, bits, states of a product group
  long V = 1;                          // vertices a group
  double spacing = 1;
  std::vector<long> stride;
  std::vector<double> prob;  // P(bit = 1) at each grid index
  std::vector<int> product;  // the product groups b0 reaches, farthest first
  long root = 0;             // b0's vertex
  struct Step {
    std::vector<int> shift;  // per axis; empty: into a single state
    double constant = 0;
  };
  std::vector<std::vector<std::vector<Step>>> steps;  // per group, action and branch
  std::vector<std::vector<long>> live;     // per group: the vertices b0 reaches, in order
  std::vector<std::vector<double>> value;  // per group: V vectors of n values
  std::vector<std::vector<int>> plan;  // per vertex: index into group.actions, -1: its start vector
  std::vector<std::vector<int>> start_action;

  // Bit i's log-odds under weights l over the local states in grid steps, rounded and
  // clamped to [-G, G] (+-G where one side has no weight).
  int OddsSteps(const double* l, int i) const;
  // A vertex's grid index per axis (its digits), its belief, and its successor under a shift.
  void Digits(long v, int* j) const {
    for (int i = 0; i < D; ++i) j[i] = static_cast<int>((v / stride[i]) % G);
  }
  void Belief(const int* j, double* b) const;
  long Successor(const int* j, const std::vector<int>& shift) const;
  // The sweeps take each group's live vertices in 64 chunks: chunk c's [first, last).
  std::pair<std::size_t, std::size_t> Chunk(int gi, std::size_t c) const;
};

// The controller of one solve: Compute() builds the grid from the inputs, solves it and
// returns the vectors to add.
class ControllerBound {
 public:
  explicit ControllerBound(SolverView solver) : in_(std::move(solver)) {}

  // The vectors of the nodes b0 reaches with at least controller_export_mass of discounted
  // probability, the most probable first (at most controller_max_vectors); none where the
  // model does not fit a controller, the deadline passed, or the controller did not settle.
  std::vector<ControllerVector> Compute(Clock::time_point deadline);

 private:
  const std::vector<Group>& groups() const { return *in_.groups; }
  const SolverOptions& options() const { return *in_.options; }
  // Compute()'s steps, on grid_.
  bool Groups();
  void Steps();
  bool LiveVertices(Clock::time_point deadline);
  bool StartValues(Clock::time_point deadline);
  bool Sweeps(Clock::time_point deadline);
  std::vector<ControllerVector> Export() const;

  SolverView in_;
  ControllerGrid grid_;
};

}  // namespace onral::plan::solver_internal
