#include "plan/solver/controller.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "common/parallel.h"
#include "plan/solver/kernels.h"

namespace onral::plan::solver_internal {

int ControllerGrid::OddsSteps(const double* l, int i) const {
  double total = 0, f = 0;
  for (int y = 0; y < n; ++y) {
    total += l[y];
    if ((y >> i) & 1) f += l[y];
  }
  if (f <= 0) return -G;
  if (f >= total) return G;
  return static_cast<int>(
      std::clamp<long>(std::lround(std::log(f / (total - f)) / spacing), -G, G));
}

void ControllerGrid::Belief(const int* j, double* b) const {
  double p[kMaxDims];
  for (int i = 0; i < D; ++i) p[i] = prob[j[i]];
  ProductBelief(p, D, b);
}

long ControllerGrid::Successor(const int* j, const std::vector<int>& shift) const {
  long u = 0;
  for (int i = 0; i < D; ++i) u += std::clamp(j[i] + shift[i], 0, G - 1) * stride[i];
  return u;
}

std::pair<std::size_t, std::size_t> ControllerGrid::Chunk(int gi, std::size_t c) const {
  const std::size_t count = live[gi].size(), size = (count + 63) / 64;
  return {std::min(count, c * size), std::min(count, (c + 1) * size)};
}

std::vector<ControllerVector> ControllerBound::Compute(Clock::time_point deadline) {
  grid_ = ControllerGrid{};
  if (!Groups()) return {};
  Steps();
  if (!LiveVertices(deadline) || !StartValues(deadline) || !Sweeps(deadline)) return {};
  return Export();
}

// The product groups and the grid's axes; false where the model does not fit (no controller).
bool ControllerBound::Groups() {
  ControllerGrid* grid = &grid_;
  const int G = options().tuning.controller_grid_points;
  const int num_groups = static_cast<int>(groups().size());
  if (G < 3 || (*in_.factored_dims).empty()) return false;
  const int D = (*in_.factored_dims)[in_.root_group];
  if (D < options().tuning.controller_min_dims) return false;
  // Every group b0 reaches: a product group of D bits or a single state with a vector. The
  // sweeps take them farthest from b0 first (breadth first order reversed), so that values
  // flow towards b0 within one sweep.
  std::vector<char> reachable(num_groups, 0);
  std::vector<int> order{in_.root_group}, product;
  reachable[in_.root_group] = 1;
  for (std::size_t head = 0; head < order.size(); ++head) {
    const int gi = order[head];
    if (groups()[gi].size() == 1) {
      if (groups()[gi].lower.count() == 0) return false;
      continue;
    }
    if ((*in_.factored_dims)[gi] != D || groups()[gi].lower.count() == 0) return false;
    product.push_back(gi);
    for (const GroupAction& ga : groups()[gi].actions) {
      for (const Branch& br : ga.branches) {
        if (!reachable[br.next_group]) {
          reachable[br.next_group] = 1;
          order.push_back(br.next_group);
        }
      }
    }
  }
  std::reverse(product.begin(), product.end());
  grid->product = product;
  // At most 2^22 vertices a group and 2^27 doubles of vectors (a sweep copies a group's).
  if (D > ControllerGrid::kMaxDims) return false;
  const int n = 1 << D;
  long V = 1;
  std::vector<long>& stride = grid->stride;
  stride.assign(D, 0);
  for (int i = 0; i < D; ++i) {
    stride[i] = V;
    V *= G;
    if (V > (1L << 22)) return false;
  }
  if (static_cast<double>(V) * n * static_cast<double>(product.size()) * 2 >
      static_cast<double>(1L << 27))
    return false;
  grid->G = G;
  grid->D = D;
  grid->n = n;
  grid->V = V;
  grid->spacing = options().tuning.controller_spacing;
  grid->prob.resize(G);
  for (int j = 0; j < G; ++j) grid->prob[j] = 1 / (1 + std::exp(-(j - G / 2) * grid->spacing));
  return true;
}

// Per group action and branch: into a product group, the posterior's shift per axis in grid
// steps (the likelihood is a product: the ratio of its bit-1 and bit-0 factors); into a single
// state, that state's best value.
void ControllerBound::Steps() {
  ControllerGrid* grid = &grid_;
  const int n = grid->n, D = grid->D;
  std::vector<std::vector<std::vector<ControllerGrid::Step>>>& steps = grid->steps;
  steps.assign(groups().size(), {});
  for (int gi : grid->product) {
    const Group& g = groups()[gi];
    steps[gi].resize(g.actions.size());
    for (std::size_t k = 0; k < g.actions.size(); ++k) {
      for (const Branch& br : g.actions[k].branches) {
        ControllerGrid::Step step;
        const Group& next = groups()[br.next_group];
        if (next.size() == 1) {
          step.constant = -std::numeric_limits<double>::infinity();
          for (int a = 0; a < next.lower.count(); ++a)
            step.constant = std::max(step.constant, next.lower.vec(a)[0]);
        } else {
          std::vector<double> l(n, 0.0);
          for (const Entry& e : br.entries) l[e.from] += e.p;
          step.shift.assign(D, 0);
          if (SumInOrder(l.data(), n) > 0) {
            for (int i = 0; i < D; ++i) step.shift[i] = grid->OddsSteps(l.data(), i);
          }
        }
        steps[gi][k].push_back(std::move(step));
      }
    }
  }
}

// b0's vertex (its marginals' nearest) and the vertices any plan can reach from it, in order
// (On-RAL: of the first group, b0's only; nearly all of the others); false: out of time.
bool ControllerBound::LiveVertices(Clock::time_point deadline) {
  ControllerGrid* grid = &grid_;
  const int G = grid->G, D = grid->D;
  const int num_groups = static_cast<int>(groups().size());
  long root = 0;
  for (int i = 0; i < D; ++i)
    root += std::clamp(grid->OddsSteps((*in_.root_belief).data(), i) + G / 2, 0, G - 1) *
            grid->stride[i];
  grid->root = root;
  std::vector<std::vector<char>> seen(num_groups);
  std::vector<std::vector<long>>& live = grid->live;
  live.assign(num_groups, {});
  for (int gi : grid->product) seen[gi].assign(grid->V, 0);
  std::vector<std::pair<int, long>> queue{{in_.root_group, root}};
  std::vector<int> digits(D);
  seen[in_.root_group][root] = 1;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    if (head % 4096 == 4095 && in_.late(deadline)) return false;
    const auto [gi, v] = queue[head];
    live[gi].push_back(v);
    grid->Digits(v, digits.data());
    for (std::size_t k = 0; k < groups()[gi].actions.size(); ++k) {
      for (std::size_t r = 0; r < grid->steps[gi][k].size(); ++r) {
        if (grid->steps[gi][k][r].shift.empty()) continue;
        const int next = groups()[gi].actions[k].branches[r].next_group;
        const long u = grid->Successor(digits.data(), grid->steps[gi][k][r].shift);
        if (!seen[next][u]) {
          seen[next][u] = 1;
          queue.push_back({next, u});
        }
      }
    }
  }
  seen.clear();
  queue.clear();
  for (int gi : grid->product) std::sort(live[gi].begin(), live[gi].end());
  return true;
}

// Each live vertex's best vector of its group (a plan already) and its action; false: out of
// time (checked per chunk, so that the time limit holds on large models).
bool ControllerBound::StartValues(Clock::time_point deadline) {
  ControllerGrid* grid = &grid_;
  const int D = grid->D, n = grid->n;
  const long V = grid->V;
  const int num_groups = static_cast<int>(groups().size());
  std::vector<std::vector<double>>& value = grid->value;
  std::vector<std::vector<int>>& plan = grid->plan;
  std::vector<std::vector<int>>& start_action = grid->start_action;
  value.assign(num_groups, {});
  plan.assign(num_groups, {});
  start_action.assign(num_groups, {});
  const int threads = ParallelThreads(64, options().threads);
  std::atomic<bool> late{false};
  for (int gi : grid->product) {
    const Group& g = groups()[gi];
    value[gi].resize(static_cast<std::size_t>(V) * n);
    plan[gi].assign(V, -1);
    start_action[gi].resize(V);
    RunParallel(64, threads, [&](std::size_t c) {
      if (in_.late(deadline)) {
        late = true;
        return;
      }
      std::vector<double> b(n);
      std::vector<int> j(D);
      const auto [first, last] = grid->Chunk(gi, c);
      for (std::size_t at = first; at < last; ++at) {
        const long v = grid->live[gi][at];
        grid->Digits(v, j.data());
        grid->Belief(j.data(), b.data());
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
  return !late;
}

// Value iteration over all nodes at once (each takes the best plan at its own belief given its
// successors'); true where it settled.
bool ControllerBound::Sweeps(Clock::time_point deadline) {
  ControllerGrid* grid = &grid_;
  const int D = grid->D, n = grid->n;
  const int threads = ParallelThreads(64, options().threads);
  std::atomic<bool> late{false};
  // Groups in order, each from the others' latest values and its own last ones, so the result
  // is the same on any number of threads.
  const double eps = 1e-9 * in_.scale;
  std::vector<double> next_value;
  // A controller cut short is a weak bound that only slows the scans: it is dropped where
  // its first sweep says kMinSweeps would not fit in its time (a controller that settles takes
  // about ten), or where the values still rose by more than 1e-4 * scale in the last sweep.
  constexpr int kMinSweeps = 6;
  const auto begin = Clock::now();
  bool settled = false;
  for (int sweep = 0; sweep < 100000 && !in_.late(deadline); ++sweep) {
    std::atomic<long> changed{0};
    std::vector<double> rise(64, 0.0);  // per chunk: the largest rise of a vertex's value
    for (int gi : grid->product) {
      const Group& g = groups()[gi];
      next_value = grid->value[gi];
      RunParallel(64, threads, [&](std::size_t c) {
        if (in_.late(deadline)) {  // the chunk keeps its last vectors (valid, but not settled)
          late = true;
          return;
        }
        std::vector<double> b(n), candidate(n);
        std::vector<int> j(D);
        long local = 0;
        const auto [first, last] = grid->Chunk(gi, c);
        if (first == last) return;
        const long low = grid->live[gi][first], high = grid->live[gi][last - 1];
        for (std::size_t at = first; at < last; ++at) {
          const long v = grid->live[gi][at];
          grid->Digits(v, j.data());
          grid->Belief(j.data(), b.data());
          double* current = next_value.data() + v * n;
          const double before = Dot(current, b.data(), n);
          double best = before;
          for (std::size_t k = 0; k < g.actions.size(); ++k) {
            const GroupAction& ga = g.actions[k];
            std::copy(ga.reward.begin(), ga.reward.end(), candidate.begin());
            for (std::size_t r = 0; r < ga.branches.size(); ++r) {
              const Branch& br = ga.branches[r];
              const ControllerGrid::Step& step = grid->steps[gi][k][r];
              if (step.shift.empty()) {
                for (const Entry& e : br.entries)
                  candidate[e.from] += in_.gamma * e.p * step.constant;
                continue;
              }
              // Within the group, the chunk's own vertices from this sweep (Gauss-Seidel), the
              // others' from the last: the same on any number of threads.
              const long u = grid->Successor(j.data(), step.shift);
              const bool own = br.next_group == gi && u >= low && u <= high;
              const double* w = (own ? next_value : grid->value[br.next_group]).data() + u * n;
              for (const Entry& e : br.entries) candidate[e.from] += in_.gamma * e.p * w[e.to];
            }
            const double x = Dot(candidate.data(), b.data(), n);
            if (x > best + eps) {
              best = x;
              std::copy(candidate.begin(), candidate.end(), current);
              grid->plan[gi][v] = static_cast<int>(k);
              ++local;
            }
          }
          rise[c] = std::max(rise[c], best - before);
        }
        changed += local;
      });
      grid->value[gi].swap(next_value);
    }
    // Every iterate is a valid bound; stop where the values hardly move any more.
    const double largest_rise = *std::max_element(rise.begin(), rise.end());
    // Cut short by the time limit: its vectors are valid, and whether it settled is the last
    // whole sweep's say.
    if (late) break;
    settled = changed == 0 || largest_rise <= 1e-4 * in_.scale;
    if (changed == 0 || largest_rise <= 1e-6 * in_.scale) break;
    if (sweep == 0 && Clock::now() + (Clock::now() - begin) * (kMinSweeps - 1) > deadline) break;
  }
  return settled;
}

// The nodes b0 reaches (its marginals' nearest vertex first), by discounted probability under
// the nodes' plans at their own beliefs; those of at least controller_export_mass join the
// vectors, the most probable first. Returns how many.
std::vector<ControllerVector> ControllerBound::Export() const {
  const ControllerGrid& grid = grid_;
  const int D = grid.D, n = grid.n;
  const long V = grid.V;
  const int num_groups = static_cast<int>(groups().size());
  std::vector<int> digits(D);
  std::vector<std::vector<double>> occupancy(num_groups), layer(num_groups), next_layer(num_groups);
  for (int gi : grid.product) {
    occupancy[gi].assign(V, 0.0);
    layer[gi].assign(V, 0.0);
    next_layer[gi].assign(V, 0.0);
  }
  layer[in_.root_group][grid.root] = 1;
  const double cutoff = 0.01 * options().tuning.controller_export_mass;
  std::vector<double> b(n);
  for (int depth = 0; depth < options().max_depth; ++depth) {
    bool any = false;
    for (int gi : grid.product) {
      for (long v = 0; v < V; ++v) {
        const double mass = layer[gi][v];
        if (mass < cutoff) continue;
        occupancy[gi][v] += mass;
        const int k = grid.plan[gi][v];
        if (k < 0) continue;  // its start vector's plan: not followed
        any = true;
        grid.Digits(v, digits.data());
        grid.Belief(digits.data(), b.data());
        const GroupAction& ga = groups()[gi].actions[k];
        for (std::size_t r = 0; r < ga.branches.size(); ++r) {
          const ControllerGrid::Step& step = grid.steps[gi][k][r];
          if (step.shift.empty()) continue;
          double p = 0;
          for (const Entry& e : ga.branches[r].entries) p += b[e.from] * e.p;
          next_layer[ga.branches[r].next_group][grid.Successor(digits.data(), step.shift)] +=
              in_.gamma * p * mass;
        }
      }
    }
    for (int gi : grid.product) {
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
  for (int gi : grid.product) {
    for (long v = 0; v < V; ++v) {
      if (occupancy[gi][v] >= options().tuning.controller_export_mass)
        picks.push_back({occupancy[gi][v], gi, v});
    }
  }
  std::sort(picks.begin(), picks.end(), [](const Pick& a, const Pick& b) {
    if (a.mass != b.mass) return a.mass > b.mass;
    return a.group != b.group ? a.group < b.group : a.vertex < b.vertex;
  });
  if (static_cast<long>(picks.size()) > options().tuning.controller_max_vectors)
    picks.resize(options().tuning.controller_max_vectors);
  std::vector<ControllerVector> vectors;
  for (const Pick& pick : picks) {
    const Group& g = groups()[pick.group];
    const int k = grid.plan[pick.group][pick.vertex];
    const int action = k < 0 ? grid.start_action[pick.group][pick.vertex] : g.actions[k].action;
    const double* values = grid.value[pick.group].data() + pick.vertex * n;
    vectors.push_back({pick.group, action, std::vector<double>(values, values + n)});
  }
  return vectors;
}

}  // namespace onral::plan::solver_internal
