// The command lines of onral-experiment and onral-curve-fit, with the real binaries: usage
// errors exit 2 with one "<tool>: usage error: ..." line, and every bad flag, config key or
// path is reported before the run starts.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "tool_run.h"

namespace onral::testing {
namespace {

namespace fs = std::filesystem;

// A small learned dataset folder (18 objects, 3 attributes, 5 behaviors; features carry the
// attributes plus noise), as onral-import and onral-learn leave one.
void WriteSmallDataset(const fs::path& dir) {
  fs::create_directories(dir / "features");
  const std::vector<std::string> behaviors = {"look", "grasp", "lift", "drop", "push"};
  const std::vector<int> senses = {1, 2, 0, 0, 2};
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::ofstream labels(dir / "labels.csv");
  labels << "object,attribute,value\n";
  std::vector<std::vector<int>> truth;
  for (int o = 0; o < 18; ++o) {
    truth.push_back({o % 2, (o / 2) % 2, (o * 7 / 3) % 2});
    const std::string object = "obj" + std::to_string(10 + o);
    labels << object << ",heavy," << truth[o][0] << '\n'
           << object << ",red," << truth[o][1] << '\n'
           << object << ",soft," << truth[o][2] << '\n';
  }
  for (std::size_t b = 0; b < behaviors.size(); ++b) {
    std::ofstream features(dir / "features" / (behaviors[b] + "_f.csv"));
    features << "object,trial,f0,f1,f2\n";
    for (int o = 0; o < 18; ++o) {
      for (int t = 1; t <= 3; ++t) {
        features << "obj" << 10 + o << ',' << t << ',' << truth[o][senses[b]] + 0.3 * gauss(rng)
                 << ',' << gauss(rng) << ',' << gauss(rng) << '\n';
      }
    }
  }
  std::ofstream(dir / "attributes.txt") << "heavy\nred\nsoft\n";
  std::ofstream(dir / "learn_complete")
      << "attributes.txt\n";  // as a finished onral-learn run leaves it
  std::ofstream(dir / "costs.csv")
      << "behavior,cost\nlook,0.5\ngrasp,4.5\nlift,2.6\ndrop,2.6\npush,4.5\n";
}

class ExperimentTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        ToolScratch("experiment_tool_test_" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    WriteSmallDataset(dir_ / "ds");
    Write("c.json",
          R"({"dataset": "small", "dataset_dir": "ds", "num_batches": 1, "trials_per_batch": 5,
                        "num_test_trials": 20})");
  }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  ToolRun Run(const std::string& args) { return RunToolBinary("onral-experiment", args, dir_); }

  fs::path dir_;
};

// One line, "<tool>: usage error: <what> (see --help)", exit status 2.
void ExpectUsageError(const ToolRun& run, const std::string& tool, const std::string& what,
                      const std::string& args) {
  EXPECT_EQ(run.status, 2) << args << "\n" << run.output;
  EXPECT_EQ(run.output, tool + ": usage error: " + what + " (see --help)\n") << args;
}

TEST_F(ExperimentTool, AValidRunWritesItsOutputs) {
  const ToolRun run = Run("--config c.json --out run --seed 3");
  ASSERT_EQ(run.status, 0) << run.output;
  for (const char* name : {"curve.csv", "attribute_accuracy.csv", "observation_check.csv",
                           "trials.jsonl", "run.json"}) {
    EXPECT_TRUE(fs::is_regular_file(dir_ / "run" / name)) << name;
  }
}

// Solves that cannot reach their gap are said on stderr, as run.json records them.
TEST_F(ExperimentTool, UnconvergedSolvesAreWarnedAbout) {
  const ToolRun run =
      Run("--config c.json --out run --set solver.max_iterations=1 --set solver.target_gap=0");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("onral-experiment: warning: "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find(
                " solves stopped at the solver's iteration or time limit before its target gap"),
            std::string::npos)
      << run.output;
  std::ifstream in(dir_ / "run" / "run.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("\"warnings\""), std::string::npos);
  EXPECT_NE(json.find("solves stopped"), std::string::npos);
}

TEST_F(ExperimentTool, BadCommandLinesExit2WithOneUsageLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--config c.json --out run --bogus", "The following argument was not expected: --bogus"},
      {"--out run", "--config is required"},
      {"--config c.json --out run --threads abc", "Could not convert: --threads = abc"},
      {"--config c.json --out run --threads 0",
       "--threads: expected a whole number in [1, 256], got 0"},
      {"--config c.json --out run --threads 100000",
       "--threads: expected a whole number in [1, 256], got 100000"},
      {"--config c.json --out run --seed -1",
       "--seed: expected a whole number in [0, 18446744073709551615], got '-1'"},
      {"--config c.json --out run --seed 18446744073709551616",
       "--seed: expected a whole number in [0, 18446744073709551615], got '18446744073709551616'"},
      {"--config c.json --out run --seed 2.5",
       "--seed: expected a whole number in [0, 18446744073709551615], got '2.5'"},
      {"--config ds --out run", "--config ds: is a directory"},
      {"--config none.json --out run", "--config none.json: no such file"},
      {"--config c.json --out c.json", "--out c.json: is not a folder"},
      {"--config c.json --out c.json/run",
       "--out c.json/run: " + (dir_ / "c.json").string() + " is not a folder"},
      {"--config c.json --out run --dataset-dir nowhere", "--dataset-dir nowhere: no such folder"},
      {"--config c.json --out run --dataset-dir c.json", "--dataset-dir c.json: is not a folder"},
      {"--config c.json --out run --set dataset_dir=nowhere",
       "--set dataset_dir=nowhere: nowhere: no such folder (the dataset folder)"},
      {"--config c.json --out run --set novalue", "--set 'novalue': expected key=value"},
      {"--config c.json --out run --set discount=1", "--set discount=1: must be in (0, 1), got 1"},
      {"--config c.json --out run --set solver.max_iteration=3",
       "--set solver.max_iteration=3: unknown key 'solver.max_iteration'"},
      {"--config c.json --out run --set learn.num_folds=1",
       "--set learn.num_folds=1: expected a whole number in [2, 1000], got 1"},
      {"--config c.json --out run --set attributes_per_query=4",
       "--set attributes_per_query=4: 4 attributes per query, but ds/attributes.txt lists 3"},
  };
  for (const auto& [args, what] : cases)
    ExpectUsageError(Run(args), "onral-experiment", what, args);
  EXPECT_FALSE(fs::exists(dir_ / "run")) << "nothing is created for a bad command line";
}

TEST_F(ExperimentTool, DuplicateKeysInTheConfigAreErrors) {
  Write("dup.json",
        R"({"dataset": "small", "dataset_dir": "ds", "discount": 0.9, "discount": 0.5})");
  const ToolRun run = Run("--config dup.json --out run");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output,
            "onral-experiment: error: dup.json: key 'discount' appears twice (JSON keeps only the "
            "last one)\n");
}

TEST_F(ExperimentTool, ConfigErrorsAreReportedBeforeTheRunStarts) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"dataset": "small", "dataset_dir": "ds", "discount": 1.0})",
       "bad.json: key 'discount': must be in (0, 1), got 1.0"},
      {R"({"dataset": "small", "dataset_dir": "ds", "learn": {"svm_c": 0}})",
       "bad.json: key 'learn.svm_c': must be > 0, got 0"},
      {R"({"dataset": "small", "dataset_dir": "ds", "delta": 0})",
       R"(bad.json: key 'delta': must be > 0 or "auto", got 0)"},
      {R"({"dataset": "small", "dataset_dir": "ds", "seeds": []})",
       "bad.json: key 'seeds': expected an array of one or more seeds, got []"},
      {R"({"dataset": "small", "dataset_dir": "ds", "seeds": [1, 2]})",
       "bad.json: key 'seeds': lists 2 seeds but a run takes one; pass --seed (make experiments "
       "passes each of its "
       "SEEDS)"},
      {R"({"dataset": "small", "dataset_dir": "ds", "alhpa": 1})", "bad.json: unknown key 'alhpa'"},
      {R"({"dataset": "small", "dataset_dir": "ds", "costs": {"look": 1}})",
       "bad.json: key 'costs': no cost for behavior 'drop'"},
      {R"({"dataset": "small", "dataset_dir": "nowhere"})",
       "bad.json: key 'dataset_dir': nowhere: no such folder (the dataset folder)"},
      {R"({"dataset": "small", "dataset_dir": "nowhere", "costs": {"look": 1}})",
       "bad.json: key 'dataset_dir': nowhere: no such folder (the dataset folder)"},
      {R"({"dataset": "small", "dataset_dir": "c.json", "costs": {"look": 1}})",
       "bad.json: key 'dataset_dir': c.json: is not a folder"},
      {"{\"dataset\": \"small\",\n \"x\": }",
       "bad.json:2:7: not valid JSON: syntax error while parsing value - "
       "unexpected '}'; expected '[', '{', or a literal"},
  };
  for (const auto& [text, what] : cases) {
    Write("bad.json", text);
    const ToolRun run = Run("--config bad.json --out run");
    EXPECT_EQ(run.status, 1) << text;
    EXPECT_EQ(run.output, "onral-experiment: error: " + what + "\n") << text;
  }
}

TEST_F(ExperimentTool, AnUnusableOutputIsReportedBeforeTheRunStarts) {
  fs::create_directories(dir_ / "run" / "curve.csv");
  const ToolRun run = Run("--config c.json --out run");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output, "onral-experiment: error: run/curve.csv: is a directory\n");
}

// A learn run killed before its end leaves no learn_complete: its attributes.txt is refused.
TEST_F(ExperimentTool, UnfinishedLearnIsRefused) {
  fs::remove(dir_ / "ds" / "learn_complete");
  const ToolRun run = Run("--config c.json --out run");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output,
            "onral-experiment: error: ds/learn_complete: missing: the last onral-learn run in this "
            "folder "
            "did not finish (rerun it)\n");
  EXPECT_FALSE(fs::exists(dir_ / "run" / "curve.csv"));
}

TEST_F(ExperimentTool, MissingDatasetFilesAreNamed) {
  fs::remove(dir_ / "ds" / "attributes.txt");
  fs::create_directories(dir_ / "ds" / "attributes.txt");
  const ToolRun run = Run("--config c.json --out run");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output, "onral-experiment: error: ds/attributes.txt: is a directory\n");
}

class CurveFitTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        ToolScratch("curve_fit_tool_test_" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    Write(
        "curves.csv",
        "panel,strategy,hours,accuracy\np,itrs,0,0.5\np,itrs,1,0.7\np,itrs,2,0.8\np,itrs,3,0.85\n");
  }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  ToolRun Run(const std::string& args) { return RunToolBinary("onral-curve-fit", args, dir_); }
  fs::path dir_;
};

TEST_F(CurveFitTool, FitsAndNamesBadInput) {
  ToolRun run = Run("--curves curves.csv --out fits.csv");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "fits.csv"));
  const std::vector<std::pair<std::string, std::string>> usage = {
      {"--curves curves.csv --out fits.csv --bogus",
       "The following argument was not expected: --bogus"},
      {"--out fits.csv", "--curves is required"},
      {"--curves . --out fits.csv", "--curves .: is a directory"},
      {"--curves none.csv --out fits.csv", "--curves none.csv: no such file"},
      {"--curves curves.csv --out .", "--out .: is a directory"},
  };
  for (const auto& [args, what] : usage) ExpectUsageError(Run(args), "onral-curve-fit", what, args);
  Write("short.csv", "panel,strategy,hours,accuracy\np,itrs,0,0.5\np,itrs,1,0.7\n");
  run = Run("--curves short.csv --out fits2.csv");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(
      run.output,
      "onral-curve-fit: error: short.csv: curve p,itrs has 2 points, a fit needs at least 3\n");
  Write("empty.csv", "");
  run = Run("--curves empty.csv --out fits2.csv");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output,
            "onral-curve-fit: error: empty.csv: empty file (expected header "
            "'panel,strategy,hours,accuracy')\n");
  Write("nan.csv", "panel,strategy,hours,accuracy\np,itrs,0,nan\n");
  run = Run("--curves nan.csv --out fits2.csv");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output,
            "onral-curve-fit: error: nan.csv:2: field accuracy: expected a finite number\n");
  EXPECT_FALSE(fs::exists(dir_ / "fits2.csv"));
}

}  // namespace
}  // namespace onral::testing
