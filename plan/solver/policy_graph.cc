// The lower bound from the returned policy's belief graph
// (SolverOptions::tuning.policy_graph_mass).
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "plan/solver/solver_internal.h"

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

// The lower bound's greedy policy (the action of the best vector at each belief) on the graph
// of the beliefs it reaches from b0 with a discounted probability of at least min_mass
// (equal beliefs merged); the others are leaves, valued by their best vector. Backups along
// that graph, deepest first and repeated until they settle (a belief may be reached again:
// a positive then a negative observation), give each node the vector of a plan: its action,
// then per observation the plan of the child. Every such vector is a valid lower bound (made
// of valid vectors only); a node keeps the better of its new and its previous vector at its
// belief, so the values only rise. Vectors that beat a node's bound are added.
void Solver::EvaluatePolicyGraph(double min_mass, long max_nodes, Clock::time_point deadline) {
  PolicyGraph graph;
  if (!BuildPolicyGraph(&graph, min_mass, max_nodes, deadline)) return;
  if (!StartGraphValues(&graph, deadline)) return;
  SweepPolicyGraph(&graph, deadline);
  AddGraphVectors(&graph, deadline);
}

// A belief snapped to the log-odds lattice (policy_graph_quantum) in the controller's product
// groups: the product of its snapped marginals (summed here: the graph's beliefs are
// normalised already). Other beliefs as they are.
const double* Solver::SnapGraphBelief(PolicyGraph* graph, int gi, const double* b) const {
  const double quantum = options_.tuning.policy_graph_quantum;
  const Group& g = groups_[gi];
  const int dims = factored_dims_.empty() ? -1 : factored_dims_[gi];
  if (!graph_quantized_ || quantum <= 0 || dims < options_.tuning.controller_min_dims ||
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
int Solver::GraphNode(PolicyGraph* graph, int gi, const double* b) const {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  std::string& key = graph->key;
  const int n = groups_[gi].size();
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
std::pair<int, int> Solver::ExpandGraphNode(PolicyGraph* graph, int id, int action) const {
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  std::vector<double>& tau = graph->tau;
  const Group& g = groups_[nodes[id].group];
  const int first_child = static_cast<int>(graph->children.size());
  int num_children = 0;
  for (const Branch& br : g.actions[action].branches) {
    tau.assign(groups_[br.next_group].size(), 0.0);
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
    nodes[child].mass += nodes[id].mass * p * gamma_;
    if (nodes.size() > before) graph->next.push_back(child);
  }
  return std::pair<int, int>{first_child, num_children};
}

// The nodes the greedy policy of the vectors reaches from b0 with a mass of at least min_mass,
// layer by layer (at most max_nodes); false: out of time.
bool Solver::BuildPolicyGraph(PolicyGraph* graph, double min_mass, long max_nodes,
                              Clock::time_point deadline) {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  std::vector<double>& beliefs = graph->beliefs;
  GraphNode(graph, root_group_, root_belief_.data());
  nodes[0].mass = 1;
  std::vector<int> layer{0};
  std::vector<int>& next = graph->next;
  std::vector<int> scan_ids;
  std::vector<const double*> scan_beliefs;
  std::vector<int> scan_best;
  std::vector<double> scan_value;
  for (int depth = 0; depth < options_.max_depth && !layer.empty(); ++depth) {
    next.clear();
    // The best vectors of the layer's nodes to expand, side by side (nothing changes the
    // vectors during the expansion, so these are what Lower() would give one by one).
    scan_ids.clear();
    scan_beliefs.clear();
    for (int id : layer) {
      const Node& node = nodes[id];
      if (node.action >= 0 || node.mass < min_mass || groups_[node.group].actions.empty()) continue;
      scan_ids.push_back(id);
      scan_beliefs.push_back(beliefs.data() + node.belief);
    }
    if (!ScanBeliefs(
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
      if (static_cast<long>(nodes.size()) >= max_nodes || Late(deadline)) break;
      const int gi = nodes[id].group;
      const Group& g = groups_[gi];
      if (g.actions.empty() || g.lower.count() == 0) continue;
      int best = 0;
      if (nodes[id].prescanned) {
        best = nodes[id].leaf_vector;
      } else {
        nodes[id].value = Lower(g, beliefs.data() + nodes[id].belief, &best);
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
      if (nodes[id].mass >= options_.tuning.policy_graph_lookahead_mass) {
        std::vector<double> b(
            beliefs.begin() + static_cast<std::ptrdiff_t>(nodes[id].belief),
            beliefs.begin() + static_cast<std::ptrdiff_t>(nodes[id].belief) + g.size());
        const Backup backup = DoBackup(gi, b);
        if (!backup.alpha.empty() && backup.lower_action != action) {
          nodes[id].alt_action = backup.lower_action;
          const auto [first, count] = ExpandGraphNode(graph, id, backup.lower_action);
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
bool Solver::StartGraphValues(PolicyGraph* graph, Clock::time_point deadline) {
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
  if (!ScanBeliefs(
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
    const Group& g = groups_[node.group];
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
const double* Solver::GraphVector(const PolicyGraph& graph, const PolicyGraphNode& node) const {
  return node.action >= 0 ? graph.alphas.data() + node.alpha
                          : groups_[node.group].lower.vec(node.leaf_vector);
}

// Backups along the graph, deepest first, repeated until they settle: each node takes the
// better of its plans (its action, then per observation the plan of the child) at its belief.
void Solver::SweepPolicyGraph(PolicyGraph* graph, Clock::time_point deadline) const {
  using Node = PolicyGraph::Node;
  std::vector<PolicyGraphNode>& nodes = graph->nodes;
  const std::vector<double>& beliefs = graph->beliefs;
  std::vector<double>& alphas = graph->alphas;
  const std::vector<PolicyGraph::Child>& children = graph->children;
  std::vector<double> alpha;
  for (int sweep = 0; sweep < 1000 && !Late(deadline); ++sweep) {
    double change = 0;
    for (int id = static_cast<int>(nodes.size()) - 1; id >= 0; --id) {
      Node& node = nodes[id];
      if (node.action < 0) continue;
      const Group& g = groups_[node.group];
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
            if (groups_[br.next_group].lower.count() > 0) w = groups_[br.next_group].lower.vec(0);
          } else if (std::isfinite(nodes[children[c].node].value)) {
            w = GraphVector(*graph, nodes[children[c].node]);
          }
          if (!w) {
            valid = false;
            break;
          }
          for (const Entry& e : br.entries) alpha[e.from] += gamma_ * e.p * w[e.to];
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
    if (change <= 1e-9 * scale_) break;
  }
}

void Solver::AddGraphVectors(PolicyGraph* graph, Clock::time_point deadline) {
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
  if (!ScanBeliefs(
          scan_ids, scan_beliefs, &scan_best, &scan_value, [&](int id) { return nodes[id].group; },
          deadline)) {
    return;
  }
  // The vectors this loop adds are those from serial start[group] on.
  std::vector<long> start(groups_.size());
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) start[gi] = groups_[gi].lower.next_serial();
  for (std::size_t j = 0; j < scan_ids.size(); ++j) {
    if (j % 64 == 63 && Late(deadline)) return;
    const Node& node = nodes[scan_ids[j]];
    Group& g = groups_[node.group];
    const int n = g.size();
    const double* b = beliefs.data() + node.belief;
    double bound = scan_value[j];
    const int first = g.lower.FirstFrom(start[node.group]);
    if (first < g.lower.count()) {
      int ignored = 0;
      bound = std::max(bound, g.lower.BestFrom(b, first, &ignored));
    }
    if (node.value > bound + 1e-6 * scale_) {
      g.lower.Add(std::vector<double>(GraphVector(*graph, node), GraphVector(*graph, node) + n),
                  node.alpha_action, true);
    }
  }
}

// The passes' schedule. With an iteration limit a pass starts at the trials k, k * growth,
// k * growth^2, ... and is merged at the next of them (waiting if need be; on one thread the
// pass runs then), so the result does not depend on the thread count or the machine's speed.
// Under a time limit only, a pass is merged as soon as it is done and the next one starts.
void Solver::ScheduleGraphPass(RunState* run) {
  if (run->free_running) {
    if (run->graph && run->graph->pass.done()) FinishGraphPass(run);
    if (!run->graph && run->iteration >= options_.tuning.policy_graph_iteration)
      StartGraphPass(run);
  } else if (run->iteration >= run->next_graph) {
    FinishGraphPass(run);
    StartGraphPass(run);
    run->next_graph = std::max(run->next_graph + 1,
                               static_cast<long>(std::ceil(static_cast<double>(run->next_graph) *
                                                           options_.tuning.policy_graph_growth)));
  }
}

// A pass runs on a copy of the solver taken now (vectors, points; the grids shared), on a
// thread of its own where there are two, while the trials go on. Under a time limit only, a
// pass that the last pass's time would take past the limit gets a larger mass threshold in
// proportion (fewer nodes), so that it ends in time instead of being cut short.
void Solver::StartGraphPass(RunState* run) {
  run->graph = std::make_unique<GraphPass>();
  GraphPass& graph = *run->graph;
  const double mass = graph_quantized_ ? options_.tuning.policy_graph_controller_mass
                                       : options_.tuning.policy_graph_mass;
  graph.min_mass = mass;
  if (run->free_running) {
    const double left = options_.max_seconds - Elapsed(), need = 1.25 * run->last_pass_seconds;
    if (need > left) graph.min_mass = std::min(1.0, mass * need / std::max(left, 1e-3));
  }
  ScanCache cache;
  std::swap(cache, cache_);  // not copied: the copy gets a smaller one of its own
  graph.copy = std::make_unique<Solver>(*this);
  std::swap(cache, cache_);
  Solver& copy = *graph.copy;
  copy.options_.threads = run->concurrent ? 1 : options_.threads;
  copy.stop_ = &graph.pass.stop();
  copy.phase_ = SolverPhase::kPolicyGraph;
  for (const Group& g : copy.groups_) graph.serials.push_back(g.lower.next_serial());
  // The graph's scan cache, handed from pass to pass: a pass's graph is mostly the last one's,
  // so its scans find their beliefs there and scan only the vectors added since. Its entries
  // are valid here too: a pass remembers scans only before it adds vectors (so their serials
  // are this solver's), and what this solver dropped since is handled as in any hit.
  if (!cache_.empty()) {
    if (run->graph_cache.empty()) {
      copy.cache_ = ScanCache(std::min<std::size_t>(cache_.limit(), std::size_t{1} << 18));
    } else {
      copy.cache_ = std::move(run->graph_cache);
    }
  }
  const Clock::time_point deadline = deadline_;
  graph.pass.Start(
      [this, deadline, pass = &graph](const std::atomic<bool>&) {
        const auto begin = Clock::now();
        pass->copy->EvaluatePolicyGraph(pass->min_mass, options_.tuning.policy_graph_max_nodes,
                                        deadline);
        pass->seconds = std::chrono::duration<double>(Clock::now() - begin).count();
      },
      run->concurrent);
}

void Solver::FinishGraphPass(RunState* run) {
  if (!run->graph) return;
  run->graph->pass.Finish();
  run->last_pass_seconds = run->graph->seconds;
  run->graph_cache = std::move(run->graph->copy->cache_);
  MergeGraphVectors(*run->graph->copy, run->graph->serials);
  run->graph.reset();
}

// By serial numbers, in O(vectors): the snapshot's vectors the copy dropped (dominated by what
// the graph added) go, the trials' vectors since the snapshot stay, the graph's vectors come
// last with new serials.
void Solver::MergeGraphVectors(const Solver& copy, const std::vector<long>& serials) {
  for (std::size_t gi = 0; gi < groups_.size(); ++gi) {
    Group& g = groups_[gi];
    const Group& c = copy.groups_[gi];
    const long snapshot = serials[gi];
    int j = 0;
    g.lower.Keep([&](int k) {
      const long serial = g.lower.serials()[k];
      if (serial >= snapshot) return true;
      while (j < c.lower.count() && c.lower.serials()[j] < serial) ++j;
      return j < c.lower.count() && c.lower.serials()[j] == serial;
    });
    const int first_added = c.lower.FirstFrom(snapshot);
    for (int k = first_added; k < c.lower.count(); ++k)
      g.lower.Append(c.lower.vec(k), c.lower.action(k));
  }
}

// The pass under way when the trials end, merged: the lower bound may rise, and reach the
// target gap.
void Solver::MergeLastGraphPass(RunState* run) {
  FinishGraphPass(run);
  const double before = run->lower;
  run->lower = std::max(run->lower, Lower(groups_[root_group_], root_belief_.data()));
  if (run->termination != Termination::kConverged &&
      RelativeGap(run->lower, run->upper) <= options_.target_gap) {
    run->termination = Termination::kConverged;
  }
  if (run->lower > before) Report(*run);
}

}  // namespace onral::plan::solver_internal
