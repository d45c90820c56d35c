#include "plan/onral_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"
#include "plan/cassandra_format.h"

namespace onral::plan {
namespace {

constexpr int kNumX = 5;  // x0 unseen, x1 seen, x2 grasped, x3 lifted, x4 dropped

// Where a role is legal and where it leads (x_to < 0: stays).
struct RoleRule {
  const char* role;
  std::vector<int> legal_in;
  int to;
};

const std::vector<RoleRule>& Rules() {
  static const std::vector<RoleRule> rules = {
      {"look", {0, 4}, 1}, {"push", {1}, -1},  {"tap", {1}, -1}, {"poke", {1}, -1},
      {"press", {1}, -1},  {"grasp", {1}, 2},  {"lift", {2}, 3}, {"hold", {3}, -1},
      {"shake", {3}, -1},  {"lower", {3}, -1}, {"drop", {3}, 4}};
  return rules;
}

const RoleRule* FindRule(const std::string& role) {
  for (const auto& r : Rules()) {
    if (role == r.role) return &r;
  }
  return nullptr;
}

std::string Bits(int y, int n) {
  std::string s(n, '0');
  for (int i = 0; i < n; ++i) s[i] = ((y >> i) & 1) ? '1' : '0';
  return s;
}

}  // namespace

std::string BehaviorRole(const std::string& behavior) {
  if (behavior == "lift_slow") return "lift";
  if (behavior == "low_drop") return "drop";
  if (behavior == "crush") return "press";
  return behavior;
}

bool IsKnownRole(const std::string& role) { return FindRule(role) != nullptr; }

std::map<std::string, double> Cy101Costs() {
  return {{"look", 0.5}, {"grasp", 4.5}, {"lift", 2.6}, {"hold", 1.0}, {"shake", 3.8},
          {"drop", 2.6}, {"push", 4.5},  {"tap", 4.2},  {"poke", 4.1}, {"press", 22.0}};
}

std::map<std::string, double> ReadActionCosts(const std::filesystem::path& path) {
  std::string text = ReadInputFile(path);
  bool comma = text.find(',') != std::string::npos;
  if (!comma) {
    std::replace(text.begin(), text.end(), '\t', ' ');
  }
  auto reader = CsvReader::FromString(text, path.string(), comma ? ',' : ' ');
  std::map<std::string, double> costs;
  std::map<std::string, int> lines;  // where each behavior's cost was given
  bool first = true;
  while (reader.Next()) {
    std::vector<std::string_view> fields;
    for (auto f : reader.fields()) {
      if (!Trim(f).empty()) fields.push_back(Trim(f));
    }
    if (fields.empty()) continue;
    // The importer's costs.csv starts with the header `behavior,cost`.
    if (first && fields.size() == 2 && fields[0] == "behavior" && fields[1] == "cost") {
      first = false;
      continue;
    }
    first = false;
    if (fields.size() < 2) reader.Fail("expected 'behavior cost'");
    const std::string behavior(fields[0]);
    double cost;
    if (!ParseDouble(fields[1], &cost) || !(cost >= 0 && cost <= Pomdp::kMaxRewardMagnitude)) {
      reader.Fail("cost of " + behavior + ": expected a finite number >= 0, got '" +
                  std::string(fields[1]) + "'");
    }
    auto [it, inserted] = lines.emplace(behavior, reader.line());
    if (!inserted) {
      reader.Fail("behavior " + behavior + " given twice (first on line " +
                  std::to_string(it->second) + ")");
    }
    costs[behavior] = cost;
  }
  if (costs.empty()) throw InputError(path.string() + ": no behavior cost");
  return costs;
}

namespace {

// The options' fields in range (the model's rewards are sums and products of them).
void ValidateModelOptions(const OnralModelOptions& options) {
  const int n = static_cast<int>(options.attributes.size());
  if (n < 1 || n > 10)
    throw std::invalid_argument("OnralModelOptions::attributes: need 1..10 attributes");
  if (std::set<std::string>(options.attributes.begin(), options.attributes.end()).size() !=
      options.attributes.size()) {
    throw std::invalid_argument("OnralModelOptions::attributes: an attribute is given twice");
  }
  if (std::set<std::string>(options.behaviors.begin(), options.behaviors.end()).size() !=
      options.behaviors.size()) {
    throw std::invalid_argument("OnralModelOptions::behaviors: a behavior is given twice");
  }
  if (!(options.failure_probability >= 0 && options.failure_probability < 1)) {
    throw std::invalid_argument("OnralModelOptions::failure_probability must be in [0, 1)");
  }
  if (!(options.discount > 0 && options.discount <= 1)) {
    throw std::invalid_argument("OnralModelOptions::discount must be in (0, 1]");
  }
  // Rewards are sums and products of these: finite inputs of a sane size keep them finite.
  auto finite_weight = [](double v) { return std::isfinite(v) && std::abs(v) <= kMaxItrsWeight; };
  if (!finite_weight(options.itrs.alpha) || !finite_weight(options.itrs.beta)) {
    throw std::invalid_argument(
        "ItrsOptions::alpha and beta must be finite, at most 1e6 in magnitude");
  }
  if (!(options.itrs.delta > 0 && std::isfinite(options.itrs.delta))) {
    throw std::invalid_argument("ItrsOptions::delta must be finite and > 0");
  }
  if (!(options.report_reward > 0 && options.report_reward <= 1e6) ||
      !(options.illegal_cost_factor >= 0 && options.illegal_cost_factor <= 1e6)) {
    throw std::invalid_argument(
        "OnralModelOptions::report_reward must be in (0, 1e6], illegal_cost_factor in [0, 1e6]");
  }
  for (const auto& [behavior, cost] : options.costs) {
    if (!(cost >= 0 && cost <= Pomdp::kMaxRewardMagnitude)) {
      throw std::invalid_argument("OnralModelOptions::costs: the cost of " + behavior + " is " +
                                  FormatDouble(cost) + ", not a finite number >= 0");
    }
  }
}

// The model's sizes: Y = 2^N values of y, S states (5 x-values times Y, then term), B behaviors,
// A actions (behaviors, then one report per y), Z observations (one per y, then none).
struct ModelSizes {
  int n, Y, S, term, B, A, Z, none;
};

// b0: x0 with y uniform, or options.prior over y.
std::vector<double> InitialBelief(const OnralModelOptions& options, const ModelSizes& m) {
  std::vector<double> belief(m.S, 0.0);
  if (options.prior.empty()) {
    for (int y = 0; y < m.Y; ++y) belief[y] = 1.0 / m.Y;
    return belief;
  }
  double total = 0;
  for (double p : options.prior) total += p;
  if (static_cast<int>(options.prior.size()) != m.Y || std::abs(total - 1) > 1e-9 ||
      !std::all_of(options.prior.begin(), options.prior.end(),
                   [](double p) { return p > 0 && p <= 1; })) {
    throw std::invalid_argument("OnralModelOptions::prior: need 2^N entries > 0 summing to 1");
  }
  for (int y = 0; y < m.Y; ++y) belief[y] = options.prior[y];
  return belief;
}

// Behavior b's transitions, observations, rewards and legality in `spec`.
void AddBehavior(int b, const std::string& behavior, const learn::ObservationModel& theta,
                 const OnralModelOptions& options, const ModelSizes& m, PomdpSpec& spec) {
  const int n = m.n, Y = m.Y, Z = m.Z, none = m.none, term = m.term;
  const double fail = options.failure_probability;
  const double illegal_reward = -options.illegal_cost_factor * options.report_reward;
  const std::string role = BehaviorRole(behavior);
  const RoleRule* rule = FindRule(role);
  if (rule == nullptr)
    throw std::invalid_argument("On-RAL model: behavior '" + behavior + "' has no known role");
  auto cost_it = options.costs.find(behavior);
  if (cost_it == options.costs.end()) cost_it = options.costs.find(role);
  if (cost_it == options.costs.end())
    throw std::invalid_argument("On-RAL model: no cost for behavior '" + behavior + "'");
  const double cost = cost_it->second;
  std::vector<const learn::ObservationModelEntry*> entries;
  std::vector<int> counts;
  for (const auto& attribute : options.attributes) {
    const auto* e = theta.Find(attribute, behavior);
    if (e == nullptr) {
      throw std::invalid_argument("On-RAL model: observation model has no entry for attribute '" +
                                  attribute + "' under behavior '" + behavior + "'");
    }
    entries.push_back(e);
    counts.push_back(e->n_labeled);
  }
  const double ie = InformationExtent(counts, options.itrs.delta);
  // P(z | y) of a successful action (Eq. 3) and its entropy Ent(s, a).
  std::vector<std::vector<double>> pz(Y, std::vector<double>(Y));
  std::vector<double> entropy(Y, 0.0);
  for (int y = 0; y < Y; ++y) {
    for (int z = 0; z < Y; ++z) {
      double p = 1;
      for (int i = 0; i < n; ++i) p *= entries[i]->Probability((y >> i) & 1, (z >> i) & 1);
      pz[y][z] = p;
    }
    entropy[y] = EntropyBits(pz[y]);
  }
  std::vector<char> legal_x(kNumX, 0), destination_x(kNumX, 0);
  for (int x : rule->legal_in) {
    legal_x[x] = 1;
    destination_x[rule->to < 0 ? x : rule->to] = 1;
  }
  for (int x = 0; x < kNumX; ++x) {
    for (int y = 0; y < Y; ++y) {
      const int s = x * Y + y;
      auto& row = spec.transitions[b][s];
      if (legal_x[x]) {
        spec.legal[s][b] = 1;
        if (rule->to < 0 || fail == 0) {
          row.push_back({rule->to < 0 ? s : rule->to * Y + y, 1.0});
        } else {
          row.push_back({rule->to * Y + y, 1 - fail});
          row.push_back({s, fail});
        }
        const double shaping = ItrsShaping(options.itrs, entropy[y], ie);
        spec.rewards[b][s] = -cost + (options.bounded_shaping ? std::min(shaping, cost) : shaping);
      } else {
        row.push_back({s, 1.0});
        spec.rewards[b][s] = illegal_reward;
      }
      // O depends on the end state: where a success lands it observes z, else none.
      double* o = &spec.observation_probabilities[b][s * Z];
      if (destination_x[x]) {
        const bool stays = rule->to < 0;
        for (int z = 0; z < Y; ++z) o[z] = (stays ? 1 - fail : 1.0) * pz[y][z];
        o[none] = stays ? fail : 0.0;
      } else {
        o[none] = 1;
      }
    }
  }
  spec.transitions[b][term].push_back({term, 1.0});
  spec.observation_probabilities[b][term * Z + none] = 1;
  spec.legal[term][b] = 1;
}

// The reports: report_<r> from any state into term, +report_reward where y = r, else minus it.
void AddReports(const OnralModelOptions& options, const ModelSizes& m, PomdpSpec& spec) {
  for (int r = 0; r < m.Y; ++r) {
    const int a = m.B + r;
    for (int s = 0; s < m.S; ++s) {
      spec.transitions[a][s].push_back({m.term, 1.0});
      spec.observation_probabilities[a][s * m.Z + m.none] = 1;
      spec.legal[s][a] = 1;
      if (s != m.term)
        spec.rewards[a][s] = (s % m.Y) == r ? options.report_reward : -options.report_reward;
    }
  }
}

}  // namespace

Pomdp BuildOnralModel(const learn::ObservationModel& theta, const OnralModelOptions& options) {
  ValidateModelOptions(options);
  std::vector<std::string> behaviors = options.behaviors;
  if (behaviors.empty()) {
    for (const auto& b : theta.Behaviors()) {
      if (IsKnownRole(BehaviorRole(b))) behaviors.push_back(b);
    }
  }
  if (behaviors.empty()) throw std::invalid_argument("On-RAL model: no behavior with a known role");
  ModelSizes m;
  m.n = static_cast<int>(options.attributes.size());
  m.Y = 1 << m.n;
  m.S = kNumX * m.Y + 1;
  m.term = kNumX * m.Y;
  m.B = static_cast<int>(behaviors.size());
  m.A = m.B + m.Y;
  m.Z = m.Y + 1;
  m.none = m.Y;

  PomdpSpec spec;
  spec.discount = options.discount;
  for (int x = 0; x < kNumX; ++x) {
    for (int y = 0; y < m.Y; ++y)
      spec.states.push_back("x" + std::to_string(x) + "_" + Bits(y, m.n));
  }
  spec.states.push_back("term");
  spec.actions = behaviors;
  for (int y = 0; y < m.Y; ++y) spec.actions.push_back("report_" + Bits(y, m.n));
  for (int y = 0; y < m.Y; ++y) spec.observations.push_back("z_" + Bits(y, m.n));
  spec.observations.push_back("none");
  spec.transitions.assign(m.A, std::vector<std::vector<Transition>>(m.S));
  spec.observation_probabilities.assign(m.A, std::vector<double>(m.S * m.Z, 0.0));
  spec.rewards.assign(m.A, std::vector<double>(m.S, 0.0));
  spec.legal.assign(m.S, std::vector<char>(m.A, 0));
  spec.initial_belief = InitialBelief(options, m);
  for (int b = 0; b < m.B; ++b) AddBehavior(b, behaviors[b], theta, options, m, spec);
  AddReports(options, m, spec);
  return Pomdp(std::move(spec));
}

std::vector<AttributeRelaxation> BuildOnralRelaxations(const learn::ObservationModel& theta,
                                                       const OnralModelOptions& options,
                                                       int max_subset, bool whole_model) {
  return RelaxationsFromNames(BuildOnralModel(theta, options), max_subset, whole_model);
}

namespace {

// Bits of a name "<prefix><0|1>*n" as y (character i is bit i), or -1.
int ParseBits(const std::string& name, const std::string& prefix, int n) {
  if (name.size() != prefix.size() + n || name.compare(0, prefix.size(), prefix) != 0) return -1;
  int y = 0;
  for (int i = 0; i < n; ++i) {
    const char c = name[prefix.size() + i];
    if (c != '0' && c != '1') return -1;
    y |= (c == '1') << i;
  }
  return y;
}

}  // namespace

std::vector<AttributeRelaxation> RelaxationsFromNames(const Pomdp& joint, int max_subset,
                                                      bool whole_model) {
  // The layout of BuildOnralModel(): states x<k>_<y> (k = 0..4) then term; behaviors then
  // report_<y>; observations z_<y> then none.
  const int Z = joint.num_observations(), S = joint.num_states(), A = joint.num_actions();
  int n = 0;
  while ((1 << n) + 1 < Z) ++n;
  const int Y = 1 << n, B = A - Y;
  if (n < 1 || Z != Y + 1 || S != kNumX * Y + 1 || B < 1 || joint.state_name(S - 1) != "term" ||
      joint.observation_name(Y) != "none") {
    return {};
  }
  for (int z = 0; z < Y; ++z) {
    if (ParseBits(joint.observation_name(z), "z_", n) != z) return {};
  }
  for (int s = 0; s + 1 < S; ++s) {
    if (ParseBits(joint.state_name(s), "x" + std::to_string(s / Y) + "_", n) != s % Y) return {};
  }
  for (int a = 0; a < A; ++a) {
    if ((a < B) == (joint.action_name(a).rfind("report_", 0) == 0)) return {};
    if (a >= B && ParseBits(joint.action_name(a), "report_", n) != a - B) return {};
  }
  auto project = [&](const std::vector<int>& bits) {
    const int k = static_cast<int>(bits.size()), Yk = 1 << k;
    auto pack = [&](int y) {
      int v = 0;
      for (int j = 0; j < k; ++j) v |= ((y >> bits[j]) & 1) << j;
      return v;
    };
    auto unpack = [&](int v) {  // the representative: other bits 0
      int y = 0;
      for (int j = 0; j < k; ++j) y |= ((v >> j) & 1) << bits[j];
      return y;
    };
    const int Sk = kNumX * Yk + 1, Ak = B + Yk, Zk = Yk + 1;
    AttributeRelaxation r;
    r.state_map.resize(S);
    for (int s = 0; s < S; ++s) r.state_map[s] = s == S - 1 ? Sk - 1 : (s / Y) * Yk + pack(s % Y);
    r.action_map.resize(A);
    for (int a = 0; a < A; ++a) r.action_map[a] = a < B ? a : B + pack(a - B);
    r.observation_map.resize(Z);
    for (int z = 0; z < Z; ++z) r.observation_map[z] = z == Y ? Zk - 1 : pack(z);
    auto representative_state = [&](int t) {
      return t == Sk - 1 ? S - 1 : (t / Yk) * Y + unpack(t % Yk);
    };
    auto representative_action = [&](int b) { return b < B ? b : B + unpack(b - B); };
    PomdpSpec spec;
    spec.discount = joint.discount();
    for (int t = 0; t < Sk; ++t) {
      spec.states.push_back(t == Sk - 1 ? "term"
                                        : "x" + std::to_string(t / Yk) + "_" + Bits(t % Yk, k));
    }
    for (int b = 0; b < Ak; ++b)
      spec.actions.push_back(b < B ? joint.action_name(b) : "report_" + Bits(b - B, k));
    for (int z = 0; z < Yk; ++z) spec.observations.push_back("z_" + Bits(z, k));
    spec.observations.push_back("none");
    spec.transitions.assign(Ak, std::vector<std::vector<Transition>>(Sk));
    spec.observation_probabilities.assign(Ak, std::vector<double>(Sk * Zk, 0.0));
    spec.rewards.assign(Ak, std::vector<double>(Sk, -std::numeric_limits<double>::infinity()));
    spec.initial_belief.assign(Sk, 0.0);
    if (joint.has_legality_mask()) {  // in memory: the representatives' legality
      spec.legal.assign(Sk, std::vector<char>(Ak, 0));
      for (int t = 0; t < Sk; ++t) {
        for (int b = 0; b < Ak; ++b)
          spec.legal[t][b] = joint.legal(representative_state(t), representative_action(b));
      }
    }
    for (int s = 0; s < S; ++s) spec.initial_belief[r.state_map[s]] += joint.initial_belief()[s];
    for (int s = 0; s < S; ++s) {
      for (int a = 0; a < A; ++a) {
        double& target = spec.rewards[r.action_map[a]][r.state_map[s]];
        target = std::max(target, joint.reward(s, a));
      }
    }
    // T and O from the representatives (SolvePomdp() checks that every state projects alike).
    for (int b = 0; b < Ak; ++b) {
      const int a = representative_action(b);
      for (int t = 0; t < Sk; ++t) {
        std::vector<double> row(Sk, 0.0);
        for (const Transition& tr : joint.transitions(a, representative_state(t)))
          row[r.state_map[tr.state]] += tr.probability;
        for (int u = 0; u < Sk; ++u) {
          if (row[u] > 0) spec.transitions[b][t].push_back({u, row[u]});
        }
        const int end = representative_state(t);
        for (int z = 0; z < Z; ++z) {
          spec.observation_probabilities[b][t * Zk + r.observation_map[z]] +=
              joint.observation_probability(a, end, z);
        }
      }
    }
    r.pomdp = std::make_shared<const Pomdp>(std::move(spec));
    return r;
  };
  // Every subset of up to max_subset (at most 4) bits, by size, each size in lexicographic
  // order; then all n bits where that is at most 4 and not among them.
  std::vector<AttributeRelaxation> relaxations;
  const int largest = std::min({max_subset, n, kMaxRelaxationBits});
  for (int k = 1; k <= largest; ++k) {
    std::vector<int> bits(k);
    for (int j = 0; j < k; ++j) bits[j] = j;
    while (true) {
      relaxations.push_back(project(bits));
      int j = k - 1;
      while (j >= 0 && bits[j] == n - k + j) --j;
      if (j < 0) break;
      ++bits[j];
      for (int l = j + 1; l < k; ++l) bits[l] = bits[l - 1] + 1;
    }
  }
  if (whole_model && n <= kMaxRelaxationBits && largest < n) {
    std::vector<int> bits(n);
    for (int j = 0; j < n; ++j) bits[j] = j;
    relaxations.push_back(project(bits));
  }
  return relaxations;
}

}  // namespace onral::plan
