#include "plan/experiment/config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "plan/experiment/recorded_trials.h"
#include "plan/onral_model.h"
#include "tests/plan/experiment/experiment_test_dataset.h"
#include "tests/testing/scratch.h"

namespace onral::plan {
namespace {

std::filesystem::path TmpDir() {
  auto dir = onral::testing::ScratchRoot() / "experiment_config_test";
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(ExperimentConfig, ParsesKeysAndOverrides) {
  nlohmann::json j = {{"dataset", "cy101"},        {"strategy", "random-legal"},
                      {"attributes_per_query", 2}, {"costs", {{"look", 0.5}}},
                      {"seeds", {3, 4}},           {"solver", {{"max_iterations", 7}}}};
  ApplyOverrides(&j, {"alpha=2.5", "solver.target_gap=0.1", "strategy=itrs"});
  const auto c = ParseExperimentConfig(j, "c.json");
  EXPECT_EQ(c.dataset, "cy101");
  EXPECT_EQ(c.dataset_dir, "out/cy101");
  EXPECT_EQ(c.loop.strategy, Strategy::kItrs);
  EXPECT_EQ(c.loop.attributes_per_query, 2);
  EXPECT_EQ(c.loop.itrs.alpha, 2.5);
  EXPECT_EQ(c.loop.solver.max_iterations, 7);
  EXPECT_EQ(c.loop.solver.target_gap, 0.1);
  EXPECT_EQ(c.seeds, (std::vector<std::uint64_t>{3, 4}));
  EXPECT_TRUE(c.loop.learn.nested_fusion_weights) << "learn's default (learn/cross_validation.h)";
  EXPECT_EQ(c.json["alpha"], 2.5) << "the recorded config is the effective one";
}

TEST(ExperimentConfig, NamesUnknownKeysAndBadValues) {
  nlohmann::json j = {{"dataset", "cy101"}, {"costs", nlohmann::json::object()}, {"alhpa", 1}};
  try {
    ParseExperimentConfig(j, "c.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "c.json: unknown key 'alhpa'");
  }
  j = {{"dataset", "cy101"}, {"costs", nlohmann::json::object()}, {"attributes_per_query", 9}};
  EXPECT_THROW(ParseExperimentConfig(j, "c.json"), InputError);
  EXPECT_THROW(ApplyOverrides(&j, {"novalue"}), std::invalid_argument);
}

// The message of the ConfigError `json` raises (empty if none).
std::string ConfigErrorOf(const nlohmann::json& json,
                          const std::map<std::string, std::string>& origins = {}) {
  try {
    ParseExperimentConfig(json, "c.json", origins);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

nlohmann::json Minimal() { return {{"dataset", "cy101"}, {"costs", {{"look", 0.5}}}}; }

TEST(ExperimentConfig, ParsesTheProtocolVariants) {
  nlohmann::json j = {{"dataset", "cy101"}, {"costs", {{"look", 0.5}}}};
  auto c = ParseExperimentConfig(j, "c.json");
  EXPECT_FALSE(c.loop.auto_delta);
  EXPECT_FALSE(c.loop.bounded_shaping);
  EXPECT_EQ(c.loop.pretraining, LoopOptions::Pretraining::kAllAttributes);
  EXPECT_FALSE(c.loop.evaluate_on_validation);
  ApplyOverrides(&j, {"delta=auto", "bounded_shaping=true", "pretraining=query",
                      "evaluate_on=validation", "strategy=itrs-calibrated"});
  c = ParseExperimentConfig(j, "c.json");
  EXPECT_TRUE(c.loop.auto_delta);
  EXPECT_TRUE(c.loop.bounded_shaping);
  EXPECT_EQ(c.loop.pretraining, LoopOptions::Pretraining::kQuery);
  EXPECT_TRUE(c.loop.evaluate_on_validation);
  EXPECT_EQ(c.loop.strategy, Strategy::kItrsCalibrated);
  j["strategy"] = "random-legal-offline";
  EXPECT_EQ(ParseExperimentConfig(j, "c.json").loop.strategy, Strategy::kRandomLegalOffline);
  const std::map<std::string, nlohmann::json> bad = {
      {"delta", "big"}, {"pretraining", "some"}, {"evaluate_on", "train"}, {"bounded_shaping", 1}};
  for (const auto& [key, value] : bad) {
    nlohmann::json b = j;
    b[key] = value;
    const std::string message = ConfigErrorOf(b);
    EXPECT_NE(message.find("c.json: key '" + key + "'"), std::string::npos) << message;
  }
}

TEST(ExperimentConfig, RejectsDuplicateKeysAtAnyDepth) {
  try {
    ParseConfigJson(R"({"dataset": "cy101", "discount": 0.5, "discount": 0.9})", "c.json");
    FAIL() << "a duplicate key was accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "c.json: key 'discount' appears twice (JSON keeps only the last one)");
  }
  try {
    ParseConfigJson(R"({"solver": {"max_seconds": 3, "target_gap": 0.1, "max_seconds": 4}})",
                    "c.json");
    FAIL() << "a duplicate nested key was accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "c.json: key 'solver.max_seconds' appears twice (JSON keeps only the last one)");
  }
  // The same key in sibling objects is fine, and the result is nlohmann's parse.
  const std::string text =
      R"({"solver": {"max_seconds": 3}, "learn": {"x": [{"max_seconds": 1}, {"max_seconds": 2}]}})";
  EXPECT_EQ(ParseConfigJson(text, "c.json"), nlohmann::json::parse(text));
}

TEST(ExperimentConfig, InvalidJsonNamesLineAndColumn) {
  try {
    ParseConfigJson("{\"dataset\": \"cy101\",\n \"x\": }", "c.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("c.json:2:7: not valid JSON: ", 0), 0u) << e.what();
  }
}

TEST(ExperimentConfig, ReadConfigFileNamesMissingFilesAndDirectories) {
  const auto dir = TmpDir() / "config_dir";
  std::filesystem::create_directories(dir);
  try {
    ReadConfigFile(dir);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir.string() + ": is a directory");
  }
  try {
    ReadConfigFile(dir / "none.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "none.json").string() + ": no such file");
  }
}

TEST(ExperimentConfig, RejectsValuesOutOfRangeNamingTheKey) {
  auto with = [](const std::string& key, const nlohmann::json& value) {
    nlohmann::json j = Minimal();
    j[key] = value;
    return ConfigErrorOf(j);
  };
  EXPECT_EQ(with("discount", 1.0), "c.json: key 'discount': must be in (0, 1), got 1.0");
  EXPECT_EQ(with("discount", 0), "c.json: key 'discount': must be in (0, 1), got 0");
  EXPECT_EQ(with("discount", "high"), "c.json: key 'discount': expected a number, got \"high\"");
  EXPECT_EQ(with("discount", true), "c.json: key 'discount': expected a number, got true");
  EXPECT_EQ(with("num_batches", 2.5),
            "c.json: key 'num_batches': expected a whole number in [0, 10000], got 2.5");
  EXPECT_EQ(with("num_batches", -1),
            "c.json: key 'num_batches': expected a whole number in [0, 10000], got -1");
  EXPECT_EQ(with("num_batches", true),
            "c.json: key 'num_batches': expected a whole number in [0, 10000], got true");
  EXPECT_EQ(with("num_test_trials", 1e12),
            "c.json: key 'num_test_trials': expected a whole number in [1, 10000000], got "
            "1000000000000.0");
  EXPECT_EQ(with("num_test_trials", 0),
            "c.json: key 'num_test_trials': expected a whole number in [1, 10000000], got 0");
  EXPECT_EQ(with("attributes_per_query", 9),
            "c.json: key 'attributes_per_query': expected a whole number in [1, 4], got 9");
  EXPECT_EQ(with("max_steps", 0),
            "c.json: key 'max_steps': expected a whole number in [1, 1000000], got 0");
  EXPECT_EQ(with("max_trial_seconds", -1),
            "c.json: key 'max_trial_seconds': must be >= 0 (0: 4 x the budget), got -1");
  EXPECT_EQ(with("failure_probability", 1),
            "c.json: key 'failure_probability': must be in [0, 1), got 1");
  EXPECT_EQ(with("report_reward", 0), "c.json: key 'report_reward': must be in (0, 1e6], got 0");
  EXPECT_EQ(with("report_reward", 2e6),
            "c.json: key 'report_reward': must be in (0, 1e6], got 2000000.0");
  EXPECT_EQ(with("alpha", -2), "c.json: key 'alpha': must be in [0, 1e6], got -2");
  EXPECT_EQ(with("beta", 1e300), "c.json: key 'beta': must be in [0, 1e6], got 1e+300");
  EXPECT_EQ(with("delta", 0), "c.json: key 'delta': must be > 0 or \"auto\", got 0");
  EXPECT_EQ(with("keep_test_trials", 1),
            "c.json: key 'keep_test_trials': expected true or false, got 1");
  EXPECT_EQ(with("strategy", "greedy"),
            "c.json: key 'strategy': unknown strategy 'greedy': expected random-legal, "
            "random-legal-offline, "
            "repeated-assembly, itrs or itrs-calibrated");
  EXPECT_EQ(with("dataset", ""), "c.json: key 'dataset': must not be empty");
  EXPECT_EQ(with("seeds", nlohmann::json::array()),
            "c.json: key 'seeds': expected an array of one or more seeds, got []");
  EXPECT_EQ(
      with("seeds", {1, -1}),
      "c.json: key 'seeds': a seed must be a whole number in [0, 18446744073709551615], got -1");
  EXPECT_EQ(with("costs", {{"look", -1}}),
            "c.json: key 'costs': cost of 'look' must be a number > 0 (seconds), got -1");
  EXPECT_EQ(with("solver", {{"max_seconds", 0}}),
            "c.json: key 'solver.max_seconds': must be > 0, got 0");
  EXPECT_EQ(
      with("solver", {{"max_iterations", -3}}),
      "c.json: key 'solver.max_iterations': expected a whole number in [0, 2147483647], got -3");
  EXPECT_EQ(with("solver", 3), "c.json: key 'solver': expected an object, got 3");
  EXPECT_EQ(with("solver", {{"max_iteration", 3}}), "c.json: unknown key 'solver.max_iteration'");
  EXPECT_EQ(with("learn", {{"num_folds", 1}}),
            "c.json: key 'learn.num_folds': expected a whole number in [2, 1000], got 1");
  EXPECT_EQ(with("learn", {{"svm_c", 0}}), "c.json: key 'learn.svm_c': must be > 0, got 0");
  // No message names an internal struct.
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, nlohmann::json>>{{"attributes_per_query", 0},
                                                           {"budget_seconds", -1},
                                                           {"discount", 2},
                                                           {"max_steps", -1}}) {
    const std::string message = with(key, value);
    EXPECT_EQ(message.find("Options::"), std::string::npos) << message;
    EXPECT_NE(message.find("'" + key + "'"), std::string::npos) << message;
  }
  // The extremes that are valid stay valid.
  nlohmann::json valid = Minimal();
  valid["seeds"] = {0, 18446744073709551615ull};
  valid["num_batches"] = 0;
  valid["discount"] = 0.999;
  EXPECT_EQ(ConfigErrorOf(valid), "");
  EXPECT_EQ(ParseExperimentConfig(valid, "c.json").seeds,
            (std::vector<std::uint64_t>{0, 18446744073709551615ull}));
}

TEST(ExperimentConfig, ErrorsOfOverridesNameTheFlag) {
  nlohmann::json j = Minimal();
  ApplyOverrides(&j, {"discount=1", "solver.max_seconds=-1"});
  const std::map<std::string, std::string> origins = {
      {"discount", "--set discount=1"}, {"solver.max_seconds", "--set solver.max_seconds=-1"}};
  try {
    ParseExperimentConfig(j, "c.json", origins);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "--set discount=1: must be in (0, 1), got 1");
    EXPECT_TRUE(e.from_command_line);
  }
  j["discount"] = 0.5;
  EXPECT_EQ(ConfigErrorOf(j, origins), "--set solver.max_seconds=-1: must be > 0, got -1");
  // A part set by a flag names the flag for its parent's error too.
  j = Minimal();
  ApplyOverrides(&j, {"discount.x=1"});
  EXPECT_EQ(ConfigErrorOf(j, {{"discount.x", "--set discount.x=1"}}),
            "--set discount.x=1: expected a number, got {\"x\":1}");
  j = Minimal();
  ApplyOverrides(&j, {"alhpa=1"});
  EXPECT_EQ(ConfigErrorOf(j, {{"alhpa", "--set alhpa=1"}}), "--set alhpa=1: unknown key 'alhpa'");
}

TEST(ExperimentConfig, MalformedOverridesAreNamed) {
  nlohmann::json j = Minimal();
  j["discount"] = 0.9;
  auto message = [&](const std::string& override_text) -> std::string {
    try {
      ApplyOverrides(&j, {override_text});
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message("novalue"), "'novalue': expected key=value");
  EXPECT_EQ(message("=3"), "'=3': expected key=value");
  EXPECT_EQ(message("solver..max_seconds=3"),
            "'solver..max_seconds=3': empty part in key 'solver..max_seconds'");
  EXPECT_EQ(message("discount.x=3"), "'discount.x=3': 'discount' is not an object");
  EXPECT_EQ(j["discount"], 0.9) << "a failed override leaves the value";
}

TEST(ExperimentConfig, MissingDatasetFolderIsNamed) {
  nlohmann::json j = {{"dataset", "cy101"},
                      {"dataset_dir", (TmpDir() / "no_such_dataset").string()}};
  EXPECT_EQ(ConfigErrorOf(j),
            "c.json: key 'dataset_dir': " + (TmpDir() / "no_such_dataset").string() +
                ": no such folder (the dataset folder)");
  j.erase("dataset_dir");
  j["dataset"] = "no_such_dataset_here";
  EXPECT_EQ(ConfigErrorOf(j),
            "c.json: key 'dataset': out/no_such_dataset_here: no such folder (the dataset folder) "
            "(dataset_dir "
            "defaults to out/<dataset>)");
}

TEST(ExperimentConfig, CheckExperimentInputsNamesWhatTheLoopWouldRejectLater) {
  const learn::Dataset recorded = testing::SmallRecordedDataset();
  nlohmann::json j = {{"dataset", "small"}, {"costs", testing::SmallCosts()}};
  const ExperimentConfig ok = ParseExperimentConfig(j, "c.json");
  EXPECT_NO_THROW(CheckExperimentInputs(ok, recorded, {"heavy", "red", "soft"}, "attributes.txt"));
  auto message = [&](const nlohmann::json& json, const std::vector<std::string>& attributes,
                     const std::map<std::string, std::string>& origins = {}) -> std::string {
    try {
      CheckExperimentInputs(ParseExperimentConfig(json, "c.json", origins), recorded, attributes,
                            "attributes.txt");
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  nlohmann::json n4 = j;
  n4["attributes_per_query"] = 4;
  EXPECT_EQ(
      message(n4, {"heavy", "red", "soft"}),
      "c.json: key 'attributes_per_query': 4 attributes per query, but attributes.txt lists 3");
  EXPECT_EQ(message(n4, {"heavy", "red", "soft"},
                    {{"attributes_per_query", "--set attributes_per_query=4"}}),
            "--set attributes_per_query=4: 4 attributes per query, but attributes.txt lists 3");
  EXPECT_EQ(message(j, {"heavy", "blue"}),
            "attributes.txt: attribute 'blue' is not in the dataset's labels.csv");
  nlohmann::json few = j;
  few["costs"] = {{"look", 1}};
  EXPECT_EQ(message(few, {"heavy"}), "c.json: key 'costs': no cost for behavior 'grasp'");
  nlohmann::json typo = j;
  typo["costs"]["lok"] = 1;
  EXPECT_EQ(message(typo, {"heavy"}),
            "c.json: key 'costs': 'lok' is not a behavior of the dataset");
}

TEST(ExperimentConfig, ReadActionCostsReadsImporterCosts) {
  const auto path = TmpDir() / "costs.csv";
  WriteFileAtomically(path, "behavior,cost\nlook,0.5\npress,22\n");
  const auto costs = ReadActionCosts(path);
  EXPECT_EQ(costs.size(), 2u);
  EXPECT_EQ(costs.at("press"), 22.0);
  WriteFileAtomically(path, "behavior,cost\nlook,fast\n");
  try {
    ReadActionCosts(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("costs.csv:2"), std::string::npos) << e.what();
  }
}

TEST(ExperimentSimulator, DeriveSeedSeparatesStreams) {
  EXPECT_EQ(DeriveSeed(1, 2, 3), DeriveSeed(1, 2, 3));
  EXPECT_NE(DeriveSeed(1, 2, 3), DeriveSeed(1, 3, 2));
  EXPECT_NE(DeriveSeed(1, 2, 3), DeriveSeed(2, 2, 3));
}

}  // namespace
}  // namespace onral::plan
