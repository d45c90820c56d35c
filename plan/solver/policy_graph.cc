#include "plan/solver/policy_graph.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "plan/solver/kernels.h"

namespace onral::plan::solver_internal {

// The lower bound's greedy policy (the action of the best vector at each belief) on the graph
// of the beliefs it reaches from b0 with a discounted probability of at least min_mass
// (equal beliefs merged); the others are leaves, valued by their best vector. Backups along
// that graph, deepest first and repeated until they settle (a belief may be reached again:
// a positive then a negative observation), give each node the vector of a plan: its action,
// then per observation the plan of the child. Every such vector is a valid lower bound (made
// of valid vectors only); a node keeps the better of its new and its previous vector at its
// belief, so the values only rise. Vectors that beat a node's bound are added.
void PolicyGraphBound::Evaluate(double min_mass, long max_nodes, Clock::time_point deadline) {
  PolicyGraph graph;
  if (!BuildPolicyGraph(&graph, min_mass, max_nodes, deadline)) return;
  if (!StartGraphValues(&graph, deadline)) return;
  SweepPolicyGraph(&graph, deadline);
  AddGraphVectors(&graph, deadline);
}

// A belief snapped to the log-odds lattice (policy_graph_quantum) in the controller's product
// groups: the product of its snapped marginals (summed here: the graph's beliefs are
// normalised already). Other beliefs as they are.
const double* PolicyGraphBound::SnapGraphBelief(PolicyGraph* graph, int gi, const double* b) const {
  const double quantum = options().tuning.policy_graph_quantum;
  const Group& g = groups()[gi];
  const int dims = (*in_.solver.factored_dims).empty() ? -1 : (*in_.solver.factored_dims)[gi];
  if (!in_.quantized || quantum <= 0 || dims < options().tuning.controller_min_dims ||
      g.size() != (1 << dims))
    return b;
  graph->marginal.assign(dims, 0.0);
  for (int y = 0; y < g.size(); ++y) {
    for (int i = 0; i < dims; ++i) {
      if ((y >> i) & 1) graph->marginal[i] += b[y];
    }
  }
  for (double& p : graph->marginal) {
    if (p <= 0 || p >= 1) continue;
    const double steps =
        std::clamp(std::round(std::log(p / (1 - p)) / quantum), -40 / quantum, 40 / quantum);
    p = 1 / (1 + std::exp(-steps * quantum));
  }
  graph->snapped.resize(g.size());
  ProductBelief(graph->marginal.data(), dims, graph->snapped.data());
  return static_cast<const double*>(graph->snapped.data());
}

// The node of belief b in group gi (equal beliefs merged; those after the root snapped), added
// where new.
int PolicyGraphBound::GraphNode(PolicyGraph* graph, int gi, const double* b) const {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  std::string& key = graph->key;
  const int n = groups()[gi].size();
  if (!nodes.empty()) b = SnapGraphBelief(graph, gi, b);
  key.assign(reinterpret_cast<const char*>(&gi), sizeof gi);
  for (int i = 0; i < n; ++i) {
    const long long q = std::llround(b[i] * 1e12);
    key.append(reinterpret_cast<const char*>(&q), sizeof q);
  }
  auto [it, inserted] = graph->index.emplace(key, static_cast<int>(nodes.size()));
  if (!inserted) return it->second;
  Node node;
  node.group = gi;
  node.belief = beliefs.size();
  beliefs.insert(beliefs.end(), b, b + n);
  nodes.push_back(node);
  return it->second;
}

// Adds the children of node id under group action `action` (beliefs merged with equal ones)
// and their masses; new ones go to graph->next (the next layer). Returns (first child, count);
// `nodes` may grow, so no references into it.
std::pair<int, int> PolicyGraphBound::ExpandGraphNode(PolicyGraph* graph, int id,
                                                      int action) const {
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  std::vector<double>& tau = graph->tau;
  const Group& g = groups()[nodes[id].group];
  const int first_child = static_cast<int>(graph->children.size());
  int num_children = 0;
  for (const Branch& br : g.actions[action].branches) {
    tau.assign(groups()[br.next_group].size(), 0.0);
    double p = 0;
    for (const Entry& e : br.entries) {
      const double w = beliefs[nodes[id].belief + e.from] * e.p;
      tau[e.to] += w;
      p += w;
    }
    ++num_children;
    if (p <= 0) {
      // Still part of the plan for the states outside the belief's support.
      graph->children.push_back({-1, &br});
      continue;
    }
    for (double& x : tau) x /= p;
    const std::size_t before = nodes.size();
    const int child = GraphNode(graph, br.next_group, tau.data());
    graph->children.push_back({child, &br});
    if (child == id) continue;
    nodes[child].mass += nodes[id].mass * p * in_.solver.gamma;
    if (nodes.size() > before) graph->next.push_back(child);
  }
  return std::pair<int, int>{first_child, num_children};
}

// The nodes the greedy policy of the vectors reaches from b0 with a mass of at least min_mass,
// layer by layer (at most max_nodes); false: out of time.
bool PolicyGraphBound::BuildPolicyGraph(PolicyGraph* graph, double min_mass, long max_nodes,
                                        Clock::time_point deadline) {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  GraphNode(graph, in_.solver.root_group, (*in_.solver.root_belief).data());
  nodes[0].mass = 1;
  std::vector<int> layer{0};
  std::vector<int>& next = graph->next;
  std::vector<int> scan_ids;
  std::vector<const double*> scan_beliefs;
  std::vector<int> scan_best;
  std::vector<double> scan_value;
  for (int depth = 0; depth < options().max_depth && !layer.empty(); ++depth) {
    next.clear();
    // The best vectors of the layer's nodes to expand, side by side (nothing changes the
    // vectors during the expansion, so these are what Lower() would give one by one).
    scan_ids.clear();
    scan_beliefs.clear();
    for (int id : layer) {
      const Node& node = nodes[id];
      if (node.action >= 0 || node.mass < min_mass || groups()[node.group].actions.empty())
        continue;
      scan_ids.push_back(id);
      scan_beliefs.push_back(beliefs.data() + node.belief);
    }
    if (!in_.scan(
            scan_ids, scan_beliefs, &scan_best, &scan_value,
            [&](int id) { return nodes[id].group; }, deadline)) {
      return false;  // out of time: nothing added
    }
    for (std::size_t j = 0; j < scan_ids.size(); ++j) {
      Node& node = nodes[scan_ids[j]];
      node.prescanned = true;
      node.leaf_vector = scan_best[j];
      node.value = scan_value[j];
    }
    for (int id : layer) {
      if (nodes[id].action >= 0 || nodes[id].mass < min_mass) continue;
      if (static_cast<long>(nodes.size()) >= max_nodes || in_.solver.late(deadline)) break;
      const int gi = nodes[id].group;
      const Group& g = groups()[gi];
      if (g.actions.empty() || g.lower.count() == 0) continue;
      int best = 0;
      if (nodes[id].prescanned) {
        best = nodes[id].leaf_vector;
      } else {
        nodes[id].value = g.lower.Best(beliefs.data() + nodes[id].belief, &best);
      }
      nodes[id].leaf_vector = best;
      nodes[id].scanned = true;
      int action = -1;
      for (std::size_t k = 0; k < g.actions.size(); ++k) {
        if (g.actions[k].action == g.lower.action(best)) action = static_cast<int>(k);
      }
      if (action < 0) continue;
      nodes[id].action = action;
      std::tie(nodes[id].first_child, nodes[id].num_children) = ExpandGraphNode(graph, id, action);
      // A node of large mass also gets the action of a full backup at its belief (one step of
      // lookahead over the vectors), where that differs; the sweeps keep the better plan.
      if (nodes[id].mass >= options().tuning.policy_graph_lookahead_mass) {
        std::vector<double> b(
            beliefs.begin() + static_cast<std::ptrdiff_t>(nodes[id].belief),
            beliefs.begin() + static_cast<std::ptrdiff_t>(nodes[id].belief) + g.size());
        const int alt = in_.backup_action(gi, b);
        if (alt >= 0 && alt != action) {
          nodes[id].alt_action = alt;
          const auto [first, count] = ExpandGraphNode(graph, id, alt);
          nodes[id].alt_first_child = first;
          nodes[id].alt_num_children = count;
        }
      }
    }
    layer.swap(next);
  }
  return true;
}

// Every node's best vector (leaves keep theirs), the scans side by side (the same vectors on
// any thread count), and the expanded nodes' own vectors to improve; false: out of time.
bool PolicyGraphBound::StartGraphValues(PolicyGraph* graph, Clock::time_point deadline) {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  std::vector<double>& alphas = graph->alphas;
  std::vector<int> scan_ids;
  std::vector<const double*> scan_beliefs;
  std::vector<int> scan_best;
  std::vector<double> scan_value;
  scan_ids.clear();
  scan_beliefs.clear();
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes[k].scanned) continue;
    scan_ids.push_back(static_cast<int>(k));
    scan_beliefs.push_back(beliefs.data() + nodes[k].belief);
  }
  if (!in_.scan(
          scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; },
          deadline)) {
    return false;
  }
  for (std::size_t j = 0; j < scan_ids.size(); ++j) {
    nodes[scan_ids[j]].value = scan_value[j];
    nodes[scan_ids[j]].leaf_vector = scan_best[j];
  }
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    Node& node = nodes[k];
    const Group& g = groups()[node.group];
    if (g.lower.count() == 0) {
      node.action = -1;
      node.value = -std::numeric_limits<double>::infinity();
      continue;
    }
    if (node.action >= 0) {
      node.alpha = alphas.size();
      alphas.insert(alphas.end(), g.lower.vec(node.leaf_vector),
                    g.lower.vec(node.leaf_vector) + g.size());
      node.alpha_action = g.lower.action(node.leaf_vector);
    }
  }
  return true;
}

// The vector of a node's plan: its own (expanded nodes) or its best one (leaves).
const double* PolicyGraphBound::GraphVector(const PolicyGraph& graph,
                                            const PolicyGraphNode& node) const {
  return node.action >= 0 ? graph.alphas.data() + node.alpha
                          : groups()[node.group].lower.vec(node.leaf_vector);
}

// Backups along the graph, deepest first, repeated until they settle: each node takes the
// better of its plans (its action, then per observation the plan of the child) at its belief.
void PolicyGraphBound::SweepPolicyGraph(PolicyGraph* graph, Clock::time_point deadline) const {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  const std::vector<double>& beliefs = graph->beliefs;
  std::vector<double>& alphas = graph->alphas;
  const std::vector<PolicyGraph::Child>& children = graph->children;
  std::vector<double> alpha;
  for (int sweep = 0; sweep < 1000 && !in_.solver.late(deadline); ++sweep) {
    double change = 0;
    for (int id = static_cast<int>(nodes.size()) - 1; id >= 0; --id) {
      Node& node = nodes[id];
      if (node.action < 0) continue;
      const Group& g = groups()[node.group];
      for (int option = 0; option < 2; ++option) {
        const int action = option == 0 ? node.action : node.alt_action;
        if (action < 0) break;
        const int first = option == 0 ? node.first_child : node.alt_first_child;
        const int count = option == 0 ? node.num_children : node.alt_num_children;
        const GroupAction& ga = g.actions[action];
        alpha = ga.reward;
        bool valid = true;
        for (int c = first; c < first + count; ++c) {
          const Branch& br = *children[c].branch;
          const double* w = nullptr;
          if (children[c].node < 0) {
            if (groups()[br.next_group].lower.count() > 0) w = groups()[br.next_group].lower.vec(0);
          } else if (std::isfinite(nodes[children[c].node].value)) {
            w = GraphVector(*graph, nodes[children[c].node]);
          }
          if (!w) {
            valid = false;
            break;
          }
          for (const Entry& e : br.entries) alpha[e.from] += in_.solver.gamma * e.p * w[e.to];
        }
        if (!valid) continue;
        const double* b = beliefs.data() + node.belief;
        const double value = Dot(alpha.data(), b, g.size());
        if (value > node.value) {
          change = std::max(change, value - node.value);
          node.value = value;
          std::copy(alpha.begin(), alpha.end(),
                    alphas.begin() + static_cast<std::ptrdiff_t>(node.alpha));
          node.alpha_action = ga.action;
        }
      }
    }
    if (change <= 1e-9 * in_.solver.scale) break;
  }
}

void PolicyGraphBound::AddGraphVectors(PolicyGraph* graph, Clock::time_point deadline) {
  using Node = PolicyGraph::Node;
  const std::vector<PolicyGraphNode>& nodes = graph->nodes;
  const std::vector<double>& beliefs = graph->beliefs;
  std::vector<int> scan_ids;
  std::vector<const double*> scan_beliefs;
  std::vector<int> scan_best;
  std::vector<double> scan_value;
  // The deepest nodes first: a node's plan goes on with its children's, so its vector may
  // only join once theirs have (or the set is at least as good at their beliefs), else the
  // greedy policy of the vectors would not follow the plan and fall short of its value. A pass
  // cut short by the deadline keeps the vectors added so far (the root's comes last) and
  // nothing when out of time before. The bound at a node is the best of the vectors there
  // before this loop (scanned side by side) and of those this loop has added so far: the same
  // value as a scan of the current set, since a vector VectorStore::Add() drops is dominated by one
  // it keeps.
  scan_ids.clear();
  scan_beliefs.clear();
  for (std::size_t k = nodes.size(); k-- > 0;) {
    if (nodes[k].action < 0) continue;
    scan_ids.push_back(static_cast<int>(k));
    scan_beliefs.push_back(beliefs.data() + nodes[k].belief);
  }
  if (!in_.scan(
          scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; },
          deadline)) {
    return;
  }
  // The vectors this loop adds are those from serial start[group] on.
  std::vector<long> start(groups().size());
  for (std::size_t gi = 0; gi < groups().size(); ++gi) start[gi] = groups()[gi].lower.next_serial();
  for (std::size_t j = 0; j < scan_ids.size(); ++j) {
    if (j % 64 == 63 && in_.solver.late(deadline)) return;
    const Node& node = nodes[scan_ids[j]];
    Group& g = (*in_.solver.groups)[node.group];
    const int n = g.size();
    const double* b = beliefs.data() + node.belief;
    double bound = scan_value[j];
    const int first = g.lower.FirstFrom(start[node.group]);
    if (first < g.lower.count()) {
      int ignored = 0;
      bound = std::max(bound, g.lower.BestFrom(b, first, &ignored));
    }
    if (node.value > bound + 1e-6 * in_.solver.scale) {
      g.lower.Add(std::vector<double>(GraphVector(*graph, node), GraphVector(*graph, node) + n),
                  node.alpha_action, true);
    }
  }
}

}  // namespace onral::plan::solver_internal
