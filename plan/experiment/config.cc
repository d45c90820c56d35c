#include "plan/experiment/config.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/format.h"
#include "common/json_strict.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/onral_model.h"

namespace onral::plan {
namespace {

using Json = nlohmann::json;

// A value as the user typed it, shortened for one-line messages.
std::string Shown(const Json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

// Names config keys in errors: the flag that set a key, else the file and the dotted key.
class KeyNamer {
 public:
  KeyNamer(const std::string& name, const std::map<std::string, std::string>& origins)
      : name_(name), origins_(origins) {}

  // The flag that set `key`, one of its parents ("solver" for "solver.max_seconds") or a
  // part of it ("discount.x" for "discount").
  const std::string* Origin(const std::string& key) const {
    for (std::string k = key;;) {
      if (auto it = origins_.find(k); it != origins_.end()) return &it->second;
      const auto dot = k.rfind('.');
      if (dot == std::string::npos) break;
      k.resize(dot);
    }
    const auto it = origins_.lower_bound(key + ".");
    if (it != origins_.end() && it->first.compare(0, key.size() + 1, key + ".") == 0)
      return &it->second;
    return nullptr;
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    if (const std::string* origin = Origin(key)) throw ConfigError(*origin + ": " + what, true);
    throw ConfigError(name_ + ": key '" + key + "': " + what, false);
  }

  [[noreturn]] void Unknown(const std::string& key) const {
    if (const std::string* origin = Origin(key))
      throw ConfigError(*origin + ": unknown key '" + key + "'", true);
    throw ConfigError(name_ + ": unknown key '" + key + "'", false);
  }

 private:
  const std::string& name_;
  const std::map<std::string, std::string>& origins_;
};

// Reads typed values strictly: nlohmann's get<int>() truncates 2.5, turns true into 1 and
// wraps -1 into a huge unsigned, each a silent surprise in a config.
class Reader {
 public:
  Reader(const Json& object, std::string prefix, const KeyNamer& namer)
      : object_(object), prefix_(std::move(prefix)), namer_(namer) {}

  std::string Key(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }
  bool Has(const std::string& key) const { return object_.contains(key); }
  const Json& At(const std::string& key) const { return object_.at(key); }
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    namer_.Fail(Key(key), what);
  }

  void CheckKeys(const std::set<std::string>& known) const {
    for (const auto& [key, value] : object_.items()) {
      if (!known.count(key)) namer_.Unknown(Key(key));
    }
  }

  void String(const std::string& key, std::string* value, bool allow_empty = false) const {
    if (!Has(key)) return;
    const Json& v = At(key);
    if (!v.is_string()) Fail(key, "expected a string, got " + Shown(v));
    if (!allow_empty && v.get_ref<const std::string&>().empty()) Fail(key, "must not be empty");
    *value = v.get<std::string>();
  }

  void Bool(const std::string& key, bool* value) const {
    if (!Has(key)) return;
    const Json& v = At(key);
    if (!v.is_boolean()) Fail(key, "expected true or false, got " + Shown(v));
    *value = v.get<bool>();
  }

  template <typename Integer>
  void Int(const std::string& key, long long min, long long max, Integer* value) const {
    if (!Has(key)) return;
    const Json& v = At(key);
    const std::string expected =
        "expected a whole number in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
    long long n = 0;
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(max)) Fail(key, expected + ", got " + Shown(v));
      n = static_cast<long long>(u);
    } else if (v.is_number_integer()) {
      n = v.get<std::int64_t>();
    } else if (v.is_number_float()) {
      const double d = v.get<double>();
      if (!(d == std::floor(d) && d >= static_cast<double>(min) && d <= static_cast<double>(max))) {
        Fail(key, expected + ", got " + Shown(v));
      }
      n = static_cast<long long>(d);
    } else {
      Fail(key, expected + ", got " + Shown(v));
    }
    if (n < min || n > max) Fail(key, expected + ", got " + Shown(v));
    *value = static_cast<Integer>(n);
  }

  // A finite number with `valid` true; `constraint` says what valid means ("must be > 0").
  template <typename Valid>
  void Double(const std::string& key, const std::string& constraint, Valid valid,
              double* value) const {
    if (!Has(key)) return;
    const Json& v = At(key);
    if (!v.is_number()) Fail(key, "expected a number, got " + Shown(v));
    const double d = v.get<double>();
    if (!std::isfinite(d) || !valid(d)) Fail(key, constraint + ", got " + Shown(v));
    *value = d;
  }

  void Seeds(const std::string& key, std::vector<std::uint64_t>* seeds) const {
    if (!Has(key)) return;
    const Json& v = At(key);
    if (!v.is_array() || v.empty())
      Fail(key, "expected an array of one or more seeds, got " + Shown(v));
    seeds->clear();
    for (const Json& seed : v) {
      if (seed.is_number_unsigned()) {
        seeds->push_back(seed.get<std::uint64_t>());
      } else if (seed.is_number_integer() && seed.get<std::int64_t>() >= 0) {
        seeds->push_back(static_cast<std::uint64_t>(seed.get<std::int64_t>()));
      } else if (seed.is_number_float() && seed.get<double>() >= 0 &&
                 seed.get<double>() <= 9007199254740992.0 &&
                 seed.get<double>() == std::floor(seed.get<double>())) {
        seeds->push_back(static_cast<std::uint64_t>(seed.get<double>()));
      } else {
        Fail(key, "a seed must be a whole number in [0, 18446744073709551615], got " + Shown(seed));
      }
    }
  }

  void Costs(const std::string& key, std::map<std::string, double>* costs) const {
    const Json& v = At(key);
    if (!v.is_object()) Fail(key, "expected an object {behavior: seconds}, got " + Shown(v));
    costs->clear();
    for (const auto& [behavior, cost] : v.items()) {
      if (!cost.is_number() || !std::isfinite(cost.get<double>()) || !(cost.get<double>() > 0)) {
        Fail(key, "cost of '" + behavior + "' must be a number > 0 (seconds), got " + Shown(cost));
      }
      (*costs)[behavior] = cost.get<double>();
    }
  }

  // The nested object `key`, as a Reader.
  Reader Object(const std::string& key) const {
    const Json& v = At(key);
    if (!v.is_object()) Fail(key, "expected an object, got " + Shown(v));
    return Reader(v, Key(key), namer_);
  }

 private:
  const Json& object_;
  std::string prefix_;
  const KeyNamer& namer_;
};

bool Positive(double x) { return x > 0; }
bool NonNegative(double x) { return x >= 0; }

// The top-level keys a config may have (ExperimentConfig lists their values).
void CheckConfigKeys(const Reader& root) {
  root.CheckKeys({"dataset",
                  "dataset_dir",
                  "strategy",
                  "attributes_per_query",
                  "num_batches",
                  "trials_per_batch",
                  "num_test_trials",
                  "budget_seconds",
                  "max_steps",
                  "max_trial_seconds",
                  "discount",
                  "failure_probability",
                  "report_reward",
                  "alpha",
                  "beta",
                  "delta",
                  "bounded_shaping",
                  "pretraining",
                  "evaluate_on",
                  "calibrated",
                  "costs",
                  "seeds",
                  "solver",
                  "learn",
                  "keep_test_trials",
                  "merge_repeated_recordings",
                  "comment"});
}

// dataset (required) and dataset_dir (default out/<dataset>).
void ParseDataset(const Reader& root, ExperimentConfig* config) {
  root.String("dataset", &config->dataset);
  if (config->dataset.empty())
    throw ConfigError(config->name + ": key 'dataset' is required", false);
  std::string dir = "out/" + config->dataset;
  root.String("dataset_dir", &dir);
  config->dataset_dir = dir;
}

// The strategy, the run's sizes and limits, and the model's discount, failures and reward.
void ParseRun(const Reader& root, LoopOptions* loop) {
  std::string strategy = "itrs";
  root.String("strategy", &strategy);
  try {
    loop->strategy = StrategyFromString(strategy);
  } catch (const std::invalid_argument& e) {
    root.Fail("strategy", e.what());
  }
  root.Int("attributes_per_query", 1, 4, &loop->attributes_per_query);
  root.Int("num_batches", 0, 10000, &loop->num_batches);
  root.Int("trials_per_batch", 0, 1000000, &loop->trials_per_batch);
  root.Int("num_test_trials", 1, 10000000, &loop->num_test_trials);
  root.Double("budget_seconds", "must be >= 0 (0: 50 for N = 1, 80 for N = 2)", NonNegative,
              &loop->budget_seconds);
  root.Int("max_steps", 1, 1000000, &loop->max_steps);
  root.Bool("merge_repeated_recordings", &loop->merge_repeated_recordings);
  root.Double("max_trial_seconds", "must be >= 0 (0: 4 x the budget)", NonNegative,
              &loop->max_trial_seconds);
  root.Double(
      "discount", "must be in (0, 1)", [](double x) { return x > 0 && x < 1; }, &loop->discount);
  root.Double(
      "failure_probability", "must be in [0, 1)", [](double x) { return x >= 0 && x < 1; },
      &loop->failure_probability);
  root.Double(
      "report_reward", "must be in (0, 1e6]", [](double x) { return x > 0 && x <= 1e6; },
      &loop->report_reward);
}

// ITRS's alpha, beta and delta (a number or "auto"), and bounded_shaping.
void ParseShaping(const Reader& root, LoopOptions* loop) {
  const auto shaping_range = [](double x) { return x >= 0 && x <= 1e6; };
  root.Double("alpha", "must be in [0, 1e6]", shaping_range, &loop->itrs.alpha);
  root.Double("beta", "must be in [0, 1e6]", shaping_range, &loop->itrs.beta);
  if (root.Has("delta") && root.At("delta").is_string()) {
    if (root.At("delta") != "auto")
      root.Fail("delta", "expected a number > 0 or \"auto\", got " + Shown(root.At("delta")));
    loop->auto_delta = true;
  } else {
    root.Double("delta", "must be > 0 or \"auto\"", Positive, &loop->itrs.delta);
  }
  root.Bool("bounded_shaping", &loop->bounded_shaping);
}

// How pretraining labels, what is evaluated on, and whether test trials are kept.
void ParseProtocol(const Reader& root, LoopOptions* loop) {
  std::string pretraining = "all-attributes";
  root.String("pretraining", &pretraining);
  if (pretraining == "query") {
    loop->pretraining = LoopOptions::Pretraining::kQuery;
  } else if (pretraining != "all-attributes") {
    root.Fail("pretraining",
              "expected \"all-attributes\" or \"query\", got \"" + pretraining + "\"");
  }
  std::string evaluate_on = "test";
  root.String("evaluate_on", &evaluate_on);
  if (evaluate_on != "test" && evaluate_on != "validation") {
    root.Fail("evaluate_on", "expected \"test\" or \"validation\", got \"" + evaluate_on + "\"");
  }
  loop->evaluate_on_validation = evaluate_on == "validation";
  root.Bool("keep_test_trials", &loop->keep_test_trials);
}

void ParseSolver(const Reader& solver, SolverOptions* options) {
  solver.CheckKeys({"target_gap", "max_iterations", "max_seconds"});
  solver.Double("target_gap", "must be >= 0", NonNegative, &options->target_gap);
  solver.Int("max_iterations", 0, std::numeric_limits<int>::max(), &options->max_iterations);
  solver.Double("max_seconds", "must be > 0", Positive, &options->max_seconds);
}

void ParseCalibrated(const Reader& calibrated, LoopOptions::Calibrated* options) {
  calibrated.CheckKeys(
      {"base_rate_prior", "shrink_theta", "fit_reliability", "fit_on_unseen_objects"});
  calibrated.Bool("base_rate_prior", &options->base_rate_prior);
  calibrated.Bool("shrink_theta", &options->shrink_theta);
  calibrated.Bool("fit_reliability", &options->fit_reliability);
  calibrated.Bool("fit_on_unseen_objects", &options->fit_on_unseen_objects);
}

void ParseLearn(const Reader& learn, learn::LearnOptions* options) {
  learn.CheckKeys({"nested_fusion_weights", "num_folds", "svm_c"});
  learn.Bool("nested_fusion_weights", &options->nested_fusion_weights);
  learn.Int("num_folds", 2, 1000, &options->folds.num_folds);
  learn.Double("svm_c", "must be > 0", Positive, &options->svm.c);
}

// The costs of a config without "costs": <dataset_dir>/costs.csv, each finite and > 0.
void ReadCostsFile(ExperimentConfig* config) {
  const std::filesystem::path costs_path = config->dataset_dir / "costs.csv";
  CheckDatasetFolder(*config);
  CheckInputFile(costs_path);
  config->costs_file = costs_path;
  config->loop.costs = ReadActionCosts(costs_path);
  for (const auto& [behavior, cost] : config->loop.costs) {
    if (!std::isfinite(cost) || !(cost > 0)) {
      throw ConfigError(costs_path.string() + ": cost of '" + behavior +
                            "' must be a number > 0, got " + FormatDouble(cost),
                        false);
    }
  }
}

}  // namespace

Json ParseConfigJson(const std::string& text, const std::string& name) {
  return ParseJsonStrictly(text, name);
}

void CheckInputFile(const std::filesystem::path& path, const std::string& what) {
  const std::string prefix = what.empty() ? "" : what + " ";
  std::error_code error;
  const auto status = std::filesystem::status(path, error);
  if (!std::filesystem::exists(status)) throw InputError(prefix + path.string() + ": no such file");
  if (std::filesystem::is_directory(status))
    throw InputError(prefix + path.string() + ": is a directory");
}

void CheckInputFolder(const std::filesystem::path& path, const std::string& what) {
  const std::string prefix = what.empty() ? "" : what + " ";
  std::error_code error;
  const auto status = std::filesystem::status(path, error);
  if (!std::filesystem::exists(status))
    throw InputError(prefix + path.string() + ": no such folder");
  if (!std::filesystem::is_directory(status))
    throw InputError(prefix + path.string() + ": is not a folder");
}

Json ReadConfigFile(const std::filesystem::path& path) {
  CheckInputFile(path);
  return ParseConfigJson(ReadFile(path), path.string());
}

void ApplyOverrides(Json* json, const std::vector<std::string>& overrides) {
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument("'" + o + "': expected key=value");
    const std::string key = o.substr(0, eq), text = o.substr(eq + 1);
    Json value = Json::parse(text, nullptr, false);
    if (value.is_discarded()) value = text;
    Json* node = json;
    std::size_t start = 0;
    for (std::size_t dot;; start = dot + 1) {
      dot = key.find('.', start);
      const std::string part =
          key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      if (part.empty()) throw std::invalid_argument("'" + o + "': empty part in key '" + key + "'");
      if (!node->is_object() && !node->is_null()) {
        if (start == 0) throw std::invalid_argument("'" + o + "': the config is not a JSON object");
        throw std::invalid_argument("'" + o + "': '" + key.substr(0, start - 1) +
                                    "' is not an object");
      }
      if (dot == std::string::npos) {
        (*node)[part] = value;
        break;
      }
      node = &(*node)[part];
    }
  }
}

ExperimentConfig ParseExperimentConfig(const Json& json, const std::string& name,
                                       const std::map<std::string, std::string>& origins) {
  const KeyNamer namer(name, origins);
  if (!json.is_object())
    throw ConfigError(name + ": expected a JSON object, got " + Shown(json), false);
  const Reader root(json, "", namer);
  CheckConfigKeys(root);
  ExperimentConfig config;
  config.name = name;
  config.origins = origins;
  config.json = json;
  ParseDataset(root, &config);
  LoopOptions& loop = config.loop;
  ParseRun(root, &loop);
  ParseShaping(root, &loop);
  ParseProtocol(root, &loop);
  root.Seeds("seeds", &config.seeds);
  if (root.Has("solver")) ParseSolver(root.Object("solver"), &loop.solver);
  if (root.Has("calibrated")) ParseCalibrated(root.Object("calibrated"), &loop.calibrated);
  if (root.Has("learn")) ParseLearn(root.Object("learn"), &loop.learn);
  if (root.Has("costs")) {
    root.Costs("costs", &loop.costs);
  } else {
    ReadCostsFile(&config);
  }
  // Every field the keys reach is checked above, so this only guards against a gap.
  try {
    loop.Validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(name + ": " + e.what(), false);
  }
  return config;
}

void CheckDatasetFolder(const ExperimentConfig& config) {
  std::error_code error;
  if (std::filesystem::is_directory(config.dataset_dir, error)) return;
  const KeyNamer namer(config.name, config.origins);
  const std::string what =
      config.dataset_dir.string() + (std::filesystem::exists(config.dataset_dir, error)
                                         ? ": is not a folder"
                                         : ": no such folder (the dataset folder)");
  if (config.json.contains("dataset_dir") || namer.Origin("dataset_dir"))
    namer.Fail("dataset_dir", what);
  namer.Fail("dataset", what + " (dataset_dir defaults to out/<dataset>)");
}

void CheckExperimentInputs(const ExperimentConfig& config, const learn::Dataset& recorded,
                           const std::vector<std::string>& attributes,
                           const std::filesystem::path& attributes_path) {
  const KeyNamer namer(config.name, config.origins);
  const LoopOptions& loop = config.loop;
  const int n = loop.attributes_per_query;
  if (static_cast<int>(attributes.size()) < n) {
    namer.Fail("attributes_per_query", std::to_string(n) + " attributes per query, but " +
                                           attributes_path.string() + " lists " +
                                           std::to_string(attributes.size()));
  }
  std::vector<int> indices;
  for (const auto& a : attributes) {
    const int index = recorded.AttributeIndex(a);
    if (index < 0) {
      throw ConfigError(
          attributes_path.string() + ": attribute '" + a + "' is not in the dataset's labels.csv",
          false);
    }
    indices.push_back(index);
  }
  if (config.costs_file.empty()) {
    // A config's own costs name behaviors the dataset has (or their roles): a typo is an error.
    for (const auto& entry : loop.costs) {
      const std::string& name = entry.first;  // a structured binding clang 14 cannot capture
      const bool known =
          std::any_of(recorded.behaviors.begin(), recorded.behaviors.end(), [&](const auto& data) {
            return data.behavior == name || BehaviorRole(data.behavior) == name;
          });
      if (!known) namer.Fail("costs", "'" + name + "' is not a behavior of the dataset");
    }
  }
  bool any_behavior = false;
  for (const auto& data : recorded.behaviors) {
    const std::string role = BehaviorRole(data.behavior);
    if (!IsKnownRole(role)) continue;
    any_behavior = true;
    if (!loop.costs.count(data.behavior) && !loop.costs.count(role)) {
      const std::string what = "no cost for behavior '" + data.behavior + "'";
      if (config.costs_file.empty()) namer.Fail("costs", what);
      throw ConfigError(config.costs_file.string() + ": " + what, false);
    }
  }
  if (!any_behavior) {
    throw ConfigError(
        (config.dataset_dir / "features").string() + ": no behavior with a known role", false);
  }
  const TrialLibrary library = BuildTrialLibrary(recorded);
  int objects = 0;
  for (const auto& [object, truth] : library.truth) {
    int labeled = 0;
    for (int index : indices) labeled += truth[index] >= 0;
    objects += labeled >= n;
  }
  if (objects < 3) {
    namer.Fail("attributes_per_query", "needs at least 3 objects labeled for " + std::to_string(n) +
                                           " of the attributes of " + attributes_path.string() +
                                           ", the dataset has " + std::to_string(objects));
  }
}

}  // namespace onral::plan
