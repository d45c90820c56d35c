// The controller lower bound of product groups (SolverOptions::controller_grid_points).
#include "plan/solver/solver_internal.h"

namespace onral::plan::solver_internal {

long Solver::ControllerLowerBound(Clock::time_point deadline) {
  const int G = options_.controller_grid_points;
  const int num_groups = static_cast<int>(groups_.size());
  if (G < 3 || factored_dims_.empty()) return 0;
  const int D = factored_dims_[root_group_];
  if (D < options_.controller_min_dims) return 0;
  // Every group b0 reaches: a product group of D bits or a single state with a vector. The
  // sweeps take them farthest from b0 first (breadth first order reversed), so that values
  // flow towards b0 within one sweep.
  std::vector<char> reachable(num_groups, 0);
  std::vector<int> order{root_group_}, product;
  reachable[root_group_] = 1;
  for (std::size_t head = 0; head < order.size(); ++head) {
    const int gi = order[head];
    if (groups_[gi].size() == 1) {
      if (groups_[gi].lower.count() == 0) return 0;
      continue;
    }
    if (factored_dims_[gi] != D || groups_[gi].lower.count() == 0) return 0;
    product.push_back(gi);
    for (const GroupAction& ga : groups_[gi].actions) {
      for (const Branch& br : ga.branches) {
        if (!reachable[br.next_group]) {
          reachable[br.next_group] = 1;
          order.push_back(br.next_group);
        }
      }
    }
  }
  std::reverse(product.begin(), product.end());
  // At most 2^22 vertices a group and 2^27 doubles of vectors (a sweep copies a group's).
  constexpr int kMaxControllerDims = 22;  // belief_of's array; the vertex limit below allows 13
  if (D > kMaxControllerDims) return 0;
  const int n = 1 << D;
  long V = 1;
  std::vector<long> stride(D);
  for (int i = 0; i < D; ++i) {
    stride[i] = V;
    V *= G;
    if (V > (1L << 22)) return 0;
  }
  if (static_cast<double>(V) * n * static_cast<double>(product.size()) * 2 > static_cast<double>(1L << 27)) return 0;
  const double spacing = options_.controller_spacing;
  std::vector<double> prob(G);
  for (int j = 0; j < G; ++j) prob[j] = 1 / (1 + std::exp(-(j - G / 2) * spacing));
  // Bit i's log-odds under weights l over the local states in grid steps, rounded and
  // clamped to [-G, G] (+-G where one side has no weight).
  auto odds_steps = [&](const double* l, int i) {
    double total = 0, f = 0;
    for (int y = 0; y < n; ++y) {
      total += l[y];
      if ((y >> i) & 1) f += l[y];
    }
    if (f <= 0) return -G;
    if (f >= total) return G;
    return static_cast<int>(std::clamp<long>(std::lround(std::log(f / (total - f)) / spacing), -G, G));
  };
  // Per group action and branch: into a product group, the posterior's shift per axis in grid
  // steps (the likelihood is a product: the ratio of its bit-1 and bit-0 factors); into a single
  // state, that state's best value.
  struct Step {
    std::vector<int> shift;  // per axis; empty: into a single state
    double constant = 0;
  };
  std::vector<std::vector<std::vector<Step>>> steps(num_groups);
  for (int gi : product) {
    const Group& g = groups_[gi];
    steps[gi].resize(g.actions.size());
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (const Branch& br : g.actions[k].branches) {
        Step step;
        const Group& next = groups_[br.next_group];
        if (next.size() == 1) {
          step.constant = -std::numeric_limits<double>::infinity();
          for (int a = 0; a < next.lower.count(); ++a) step.constant = std::max(step.constant, next.lower.vec(a)[0]);
        } else {
          std::vector<double> l(n, 0.0);
          for (const Entry& e : br.entries) l[e.from] += e.p;
          step.shift.assign(D, 0);
          if (SumInOrder(l.data(), n) > 0) {
            for (int i = 0; i < D; ++i) step.shift[i] = odds_steps(l.data(), i);
          }
        }
        steps[gi][k].push_back(std::move(step));
      }
    }
  }
  // A vertex's grid index per axis (its digits), its belief, and its successor under a shift.
  auto digits_of = [&](long v, int* j) {
    for (int i = 0; i < D; ++i) j[i] = static_cast<int>((v / stride[i]) % G);
  };
  auto belief_of = [&](const int* j, double* b) {
    double p[kMaxControllerDims];
    for (int i = 0; i < D; ++i) p[i] = prob[j[i]];
    ProductBelief(p, D, b);
  };
  auto successor = [&](const int* j, const std::vector<int>& shift) {
    long u = 0;
    for (int i = 0; i < D; ++i) u += std::clamp(j[i] + shift[i], 0, G - 1) * stride[i];
    return u;
  };
  // The vertex of b0 (its marginals' nearest) and the vertices any plan can reach from it
  // (On-RAL: of the first group, b0's only; nearly all of the others), in order.
  long root = 0;
  for (int i = 0; i < D; ++i) root += std::clamp(odds_steps(root_belief_.data(), i) + G / 2, 0, G - 1) * stride[i];
  std::vector<std::vector<char>> seen(num_groups);
  std::vector<std::vector<long>> live(num_groups);
  for (int gi : product) seen[gi].assign(V, 0);
  std::vector<std::pair<int, long>> queue{{root_group_, root}};
  std::vector<int> digits(D);
  seen[root_group_][root] = 1;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    if (head % 4096 == 4095 && Late(deadline)) return 0;
    const auto [gi, v] = queue[head];
    live[gi].push_back(v);
    digits_of(v, digits.data());
    for (std::size_t k = 0; k < groups_[gi].actions.size(); ++k) {
      for (std::size_t r = 0; r < steps[gi][k].size(); ++r) {
        if (steps[gi][k][r].shift.empty()) continue;
        const int next = groups_[gi].actions[k].branches[r].next_group;
        const long u = successor(digits.data(), steps[gi][k][r].shift);
        if (!seen[next][u]) {
          seen[next][u] = 1;
          queue.push_back({next, u});
        }
      }
    }
  }
  seen.clear();
  queue.clear();
  for (int gi : product) std::sort(live[gi].begin(), live[gi].end());
  // Start: each vertex's best vector of its group (a plan already). The sweeps take each
  // group's live vertices in 64 chunks.
  std::vector<std::vector<double>> value(num_groups);
  std::vector<std::vector<int>> plan(num_groups);  // per vertex: index into group.actions, -1: its start vector
  std::vector<std::vector<int>> start_action(num_groups);
  const int threads = ParallelThreads(64, options_.threads);
  auto chunk_of = [&](int gi, std::size_t c) {
    const std::size_t count = live[gi].size(), size = (count + 63) / 64;
    return std::pair<std::size_t, std::size_t>{std::min(count, c * size), std::min(count, (c + 1) * size)};
  };
  // Out of time (checked per chunk, so that the time limit holds on large models): dropped.
  std::atomic<bool> late{false};
  for (int gi : product) {
    const Group& g = groups_[gi];
    value[gi].resize(static_cast<std::size_t>(V) * n);
    plan[gi].assign(V, -1);
    start_action[gi].resize(V);
    RunParallel(64, threads, [&](std::size_t c) {
      if (Late(deadline)) {
        late = true;
        return;
      }
      std::vector<double> b(n);
      std::vector<int> j(D);
      const auto [first, last] = chunk_of(gi, c);
      for (std::size_t at = first; at < last; ++at) {
        const long v = live[gi][at];
        digits_of(v, j.data());
        belief_of(j.data(), b.data());
        int best = 0;
        double best_value = -std::numeric_limits<double>::infinity();
        for (int k = 0; k < g.lower.count(); ++k) {
          const double x = Dot(g.lower.vec(k), b.data(), n);
          if (x > best_value) best_value = x, best = k;
        }
        std::copy(g.lower.vec(best), g.lower.vec(best) + n, value[gi].begin() + v * n);
        start_action[gi][v] = g.lower.action(best);
      }
    });
  }
  if (late) return 0;
  // Value iteration: groups in order, each from the others' latest values and its own last
  // ones, so the result is the same on any number of threads.
  const double eps = 1e-9 * scale_;
  std::vector<double> next_value;
  // A controller cut short is a weak bound that only slows the scans: it is dropped where
  // its first sweep says kMinSweeps would not fit in its time (a controller that settles takes
  // about ten), or where the values still rose by more than 1e-4 * scale in the last sweep.
  constexpr int kMinSweeps = 6;
  const auto begin = Clock::now();
  bool settled = false;
  for (int sweep = 0; sweep < 100000 && !Late(deadline); ++sweep) {
    std::atomic<long> changed{0};
    std::vector<double> rise(64, 0.0);  // per chunk: the largest rise of a vertex's value
    for (int gi : product) {
      const Group& g = groups_[gi];
      next_value = value[gi];
      RunParallel(64, threads, [&](std::size_t c) {
        if (Late(deadline)) {  // the chunk keeps its last vectors (valid, but not settled)
          late = true;
          return;
        }
        std::vector<double> b(n), candidate(n);
        std::vector<int> j(D);
        long local = 0;
        const auto [first, last] = chunk_of(gi, c);
        if (first == last) return;
        const long low = live[gi][first], high = live[gi][last - 1];
        for (std::size_t at = first; at < last; ++at) {
          const long v = live[gi][at];
          digits_of(v, j.data());
          belief_of(j.data(), b.data());
          double* current = next_value.data() + v * n;
          const double before = Dot(current, b.data(), n);
          double best = before;
          for (std::size_t k = 0; k < g.actions.size(); ++k) {
            const GroupAction& ga = g.actions[k];
            std::copy(ga.reward.begin(), ga.reward.end(), candidate.begin());
            for (std::size_t r = 0; r < ga.branches.size(); ++r) {
              const Branch& br = ga.branches[r];
              const Step& step = steps[gi][k][r];
              if (step.shift.empty()) {
                for (const Entry& e : br.entries) candidate[e.from] += gamma_ * e.p * step.constant;
                continue;
              }
              // Within the group, the chunk's own vertices from this sweep (Gauss-Seidel), the
              // others' from the last: the same on any number of threads.
              const long u = successor(j.data(), step.shift);
              const bool own = br.next_group == gi && u >= low && u <= high;
              const double* w = (own ? next_value : value[br.next_group]).data() + u * n;
              for (const Entry& e : br.entries) candidate[e.from] += gamma_ * e.p * w[e.to];
            }
            const double x = Dot(candidate.data(), b.data(), n);
            if (x > best + eps) {
              best = x;
              std::copy(candidate.begin(), candidate.end(), current);
              plan[gi][v] = static_cast<int>(k);
              ++local;
            }
          }
          rise[c] = std::max(rise[c], best - before);
        }
        changed += local;
      });
      value[gi].swap(next_value);
    }
    // Every iterate is a valid bound; stop where the values hardly move any more.
    const double largest_rise = *std::max_element(rise.begin(), rise.end());
    // Cut short by the time limit: its vectors are valid, and whether it settled is the last
    // whole sweep's say.
    if (late) break;
    settled = changed == 0 || largest_rise <= 1e-4 * scale_;
    if (changed == 0 || largest_rise <= 1e-6 * scale_) break;
    if (sweep == 0 && Clock::now() + (Clock::now() - begin) * (kMinSweeps - 1) > deadline) break;
  }
  if (!settled) return 0;
  // The nodes b0 reaches (its marginals' nearest vertex first), by discounted probability
  // under the nodes' plans at their own beliefs.
  std::vector<std::vector<double>> occupancy(num_groups), layer(num_groups), next_layer(num_groups);
  for (int gi : product) {
    occupancy[gi].assign(V, 0.0);
    layer[gi].assign(V, 0.0);
    next_layer[gi].assign(V, 0.0);
  }
  layer[root_group_][root] = 1;
  const double cutoff = 0.01 * options_.controller_export_mass;
  std::vector<double> b(n);
  for (int depth = 0; depth < options_.max_depth; ++depth) {
    bool any = false;
    for (int gi : product) {
      for (long v = 0; v < V; ++v) {
        const double mass = layer[gi][v];
        if (mass < cutoff) continue;
        occupancy[gi][v] += mass;
        const int k = plan[gi][v];
        if (k < 0) continue;  // its start vector's plan: not followed
        any = true;
        digits_of(v, digits.data());
        belief_of(digits.data(), b.data());
        const GroupAction& ga = groups_[gi].actions[k];
        for (std::size_t r = 0; r < ga.branches.size(); ++r) {
          const Step& step = steps[gi][k][r];
          if (step.shift.empty()) continue;
          double p = 0;
          for (const Entry& e : ga.branches[r].entries) p += b[e.from] * e.p;
          next_layer[ga.branches[r].next_group][successor(digits.data(), step.shift)] += gamma_ * p * mass;
        }
      }
    }
    for (int gi : product) {
      layer[gi].swap(next_layer[gi]);
      std::fill(next_layer[gi].begin(), next_layer[gi].end(), 0.0);
    }
    if (!any) break;
  }
  struct Pick {
    double mass;
    int group;
    long vertex;
  };
  std::vector<Pick> picks;
  for (int gi : product) {
    for (long v = 0; v < V; ++v) {
      if (occupancy[gi][v] >= options_.controller_export_mass) picks.push_back({occupancy[gi][v], gi, v});
    }
  }
  std::sort(picks.begin(), picks.end(), [](const Pick& a, const Pick& b) {
    if (a.mass != b.mass) return a.mass > b.mass;
    return a.group != b.group ? a.group < b.group : a.vertex < b.vertex;
  });
  if (static_cast<long>(picks.size()) > options_.controller_max_vectors) picks.resize(options_.controller_max_vectors);
  for (const Pick& pick : picks) {
    Group& g = groups_[pick.group];
    const int k = plan[pick.group][pick.vertex];
    const int action = k < 0 ? start_action[pick.group][pick.vertex] : g.actions[k].action;
    g.lower.Append(value[pick.group].data() + pick.vertex * n, action);
  }
  return static_cast<long>(picks.size());
}

}  // namespace onral::plan::solver_internal
