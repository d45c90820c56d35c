// The lower bound from the returned policy's belief graph
// (SolverOptions::tuning.policy_graph_mass): the greedy policy of the lower-bound vectors
// followed from b0, its plans backed up along the graph, their vectors added where they beat
// the bound. Internal: not installed.
#pragma once

#include <functional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "plan/solver.h"
#include "plan/solver/group.h"
#include "plan/solver/solver_view.h"

namespace onral::plan::solver_internal {

// A node of a pass's graph: a belief, its mass, and its plans.
struct PolicyGraphNode {
  int group = 0, action = -1;  // action: index into group.actions; -1: a leaf
  std::size_t belief = 0;      // offset into beliefs
  std::size_t alpha = 0;       // offset into alphas (expanded nodes)
  int alpha_action = 0;        // the first action of the node's plan
  int leaf_vector = 0;         // the best vector at the start (a leaf keeps it)
  bool scanned = false;        // leaf_vector and value set
  bool prescanned = false;     // leaf_vector and value set before expanding, not yet counted
  double mass = 0, value = 0;
  int first_child = 0, num_children = 0;
  // A second plan (policy_graph_lookahead_mass): its action and children.
  int alt_action = -1, alt_first_child = 0, alt_num_children = 0;
};

// The graph of a pass: its nodes, their beliefs and vectors, the children of their plans, and
// the index that merges equal beliefs.
struct PolicyGraph {
  using Node = PolicyGraphNode;
  struct Child {
    int node;  // -1: a branch the node's belief cannot take (its vector: the group's first)
    const Branch* branch;
  };
  std::vector<Node> nodes;
  std::vector<double> beliefs, alphas;
  std::vector<Child> children;
  std::unordered_map<std::string, int> index;
  std::string key;                        // GraphNode()'s scratch
  std::vector<double> snapped, marginal;  // SnapGraphBelief()'s
  std::vector<double> tau;                // ExpandGraphNode()'s
  std::vector<int> next;                  // the layer being built
};

// What a pass reads of a solver (its copy of one), borrowed for the pass's length.
struct PolicyGraphInputs {
  SolverView solver;       // Evaluate() adds vectors to the groups' lower bounds
  bool quantized = false;  // the controller's vectors are in: beliefs snap to its lattice
  // The best vectors at beliefs `at` (belief j in group group_of(ids[j])), as the solver's
  // batched scans give them; false: out of time.
  std::function<bool(const std::vector<int>& ids, const std::vector<const double*>& at,
                     std::vector<int>* best, std::vector<double>* value,
                     const std::function<int(int)>& group_of, Clock::time_point deadline)>
      scan;
  // The group action (index into group.actions) of a full backup's lower bound at b in group
  // gi; -1 where the backup has no vector.
  std::function<int(int gi, const std::vector<double>& b)> backup_action;
};

// One pass: Evaluate() builds the graph from b0, backs it up and adds the vectors.
class PolicyGraphBound {
 public:
  explicit PolicyGraphBound(PolicyGraphInputs inputs) : in_(std::move(inputs)) {}

  // The graph of the beliefs the greedy policy reaches from b0 with a discounted probability
  // of at least min_mass (at most max_nodes nodes), its vectors added to the groups where they
  // beat the bound; a pass out of time keeps what it added so far.
  void Evaluate(double min_mass, long max_nodes, Clock::time_point deadline);

 private:
  const std::vector<Group>& groups() const { return *in_.solver.groups; }
  const SolverOptions& options() const { return *in_.solver.options; }
  // Evaluate()'s steps, on the graph they fill.
  const double* SnapGraphBelief(PolicyGraph* graph, int gi, const double* b) const;
  int GraphNode(PolicyGraph* graph, int gi, const double* b) const;
  std::pair<int, int> ExpandGraphNode(PolicyGraph* graph, int id, int action) const;
  bool BuildPolicyGraph(PolicyGraph* graph, double min_mass, long max_nodes,
                        Clock::time_point deadline);
  bool StartGraphValues(PolicyGraph* graph, Clock::time_point deadline);
  const double* GraphVector(const PolicyGraph& graph, const PolicyGraphNode& node) const;
  void SweepPolicyGraph(PolicyGraph* graph, Clock::time_point deadline) const;
  void AddGraphVectors(PolicyGraph* graph, Clock::time_point deadline);

  PolicyGraphInputs in_;
};

}  // namespace onral::plan::solver_internal
