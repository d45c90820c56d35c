// onral-synth's command line and config, with the real binary: every numeric flag and config
// value is range-checked and named; usage errors exit 2 with one line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "data/synth/synth_config.h"
#include "tests/pipeline/tool_run.h"

namespace onral::synth {
namespace {

namespace fs = std::filesystem;
using onral::testing::RunToolBinary;
using onral::testing::ToolRun;
using onral::testing::ToolScratch;

std::string ConfigError(const std::string& text) {
  GeneratorOptions options;
  try {
    ApplyConfigText(text, "s.json", options);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(SynthConfig, RejectsBadValuesNamingTheKey) {
  EXPECT_EQ(ConfigError(R"({"objects": -5})"),
            "s.json: key 'objects': expected a whole number in [0, 999], got -5");
  EXPECT_EQ(ConfigError(R"({"objects": 2.5})"),
            "s.json: key 'objects': expected a whole number in [0, 999], got 2.5");
  EXPECT_EQ(ConfigError(R"({"objects": true})"),
            "s.json: key 'objects': expected a whole number in [0, 999], got true");
  EXPECT_EQ(ConfigError(R"({"trials": 0})"),
            "s.json: key 'trials': expected a whole number in [1, 9999], got 0");
  EXPECT_EQ(ConfigError(R"({"trials": 1e12})"),
            "s.json: key 'trials': expected a whole number in [1, 9999], got 1000000000000.0");
  EXPECT_EQ(ConfigError(R"({"seed": -1})"),
            "s.json: key 'seed': expected a whole number in [0, 18446744073709551615], got -1");
  EXPECT_EQ(ConfigError(R"({"threads": 0})"),
            "s.json: key 'threads': expected a whole number in [1, 256], got 0");
  EXPECT_EQ(ConfigError(R"({"behaviors": []})"),
            "s.json: key 'behaviors': expected a non-empty array of behavior names, got []");
  EXPECT_EQ(ConfigError(R"({"behaviors": ["look", "look"]})"),
            "s.json: key 'behaviors': 'look' appears twice");
  EXPECT_EQ(ConfigError(R"({"render": {"width": 10}})"),
            "s.json: key 'render.width': expected a whole number in [16, 4096], got 10");
  EXPECT_EQ(ConfigError(R"({"render": {"widht": 100}})"), "s.json: unknown key 'render.widht'");
  EXPECT_EQ(ConfigError(R"({"render": {"vibro_rate_hz": -1}})"),
            "s.json: key 'render.vibro_rate_hz': expected a number in [100, 10000], got -1");
  EXPECT_EQ(ConfigError(R"({"render": 3})"), "s.json: key 'render': expected an object, got 3");
  EXPECT_EQ(ConfigError(R"({"rules": {"heavy_min_kg": -1}})"),
            "s.json: key 'rules.heavy_min_kg': expected a number in [0, 100], got -1");
  EXPECT_EQ(ConfigError(R"({"rules": {"heavy_min_kg": 0.05}})"),
            "s.json: key 'rules': light_max_kg (0.08) must be below heavy_min_kg (0.05)");
  EXPECT_EQ(ConfigError(R"({"rules": {"hardness": 0.5}})"), "s.json: unknown key 'rules.hardness'");
  EXPECT_EQ(ConfigError(R"({"extra_objects": [{"name": "a", "colour": "red"}]})"),
            "s.json: extra object 'a': unknown key 'colour'");
  EXPECT_EQ(ConfigError(R"({"extra_objects": [{"name": "a", "container": 1}]})"),
            "s.json: extra object 'a': key 'container': expected true or false, got 1");
  EXPECT_EQ(ConfigError(R"({"extra_objects": [{"name": "a", "size_m": 1}]})"),
            "s.json: extra object 'a': key 'size_m': expected a number in (0.01, 0.14], got 1");
  EXPECT_EQ(ConfigError(R"({"extra_objects": [{"name": "a", "hardness": "soft"}]})"),
            "s.json: extra object 'a': key 'hardness': expected a number in [0, 1], got \"soft\"");
  EXPECT_EQ(ConfigError(R"({"trials": 2, "trials": 3})"),
            "s.json: key 'trials' appears twice (JSON keeps only the last one)");
  EXPECT_EQ(ConfigError(R"({"render": {"width": 80, "width": 90}})"),
            "s.json: key 'render.width' appears twice (JSON keeps only the last one)");
  EXPECT_EQ(ConfigError("{\"objects\": 3,\n \"trials\": }"),
            "s.json:2:12: not valid JSON: syntax error while parsing value - unexpected '}'; "
            "expected '[', '{', or a "
            "literal");
  // Valid extremes stay valid.
  EXPECT_EQ(
      ConfigError(
          R"({"objects": 0, "trials": 9999, "seed": 18446744073709551615, "render": {"width": 16}})"),
      "");
}

class SynthTool : public ::testing::Test {
 protected:
  // One folder per test: ctest runs the tests of this fixture side by side.
  void SetUp() override {
    dir_ = ToolScratch(std::string("synth_tool_test_") +
                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  ToolRun Run(const std::string& args) { return RunToolBinary("onral-synth", args, dir_); }
  fs::path dir_;
};

TEST_F(SynthTool, BadFlagsExit2NamingTheFlag) {
  std::ofstream(dir_ / "file.txt") << "x";
  std::ofstream(dir_ / "bad.json") << R"({"objects": -5})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--out r --bogus", "The following argument was not expected: --bogus"},
      {"--objects 3", "--out is required"},
      {"--out r --objects -5", "--objects: expected a whole number in [0, 999], got '-5'"},
      {"--out r --objects 1000", "--objects: expected a whole number in [0, 999], got '1000'"},
      {"--out r --objects nan", "--objects: expected a whole number in [0, 999], got 'nan'"},
      {"--out r --objects 2.5", "--objects: expected a whole number in [0, 999], got '2.5'"},
      {"--out r --objects 0",
       "--objects 0 and no extra_objects in the config: nothing to generate"},
      {"--out r --trials 0", "--trials: expected a whole number in [1, 9999], got '0'"},
      {"--out r --trials -1", "--trials: expected a whole number in [1, 9999], got '-1'"},
      {"--out r --trials 99999999999",
       "--trials: expected a whole number in [1, 9999], got '99999999999'"},
      {"--out r --seed -1",
       "--seed: expected a whole number in [0, 18446744073709551615], got '-1'"},
      {"--out r --seed 18446744073709551616",
       "--seed: expected a whole number in [0, 18446744073709551615], got '18446744073709551616'"},
      {"--out r --threads -2", "--threads: expected a whole number in [0, 256], got '-2'"},
      {"--out r --threads 100000", "--threads: expected a whole number in [0, 256], got '100000'"},
      {"--out r --behaviors look,look", "--behaviors: 'look' appears twice"},
      {"--out r --config .", "--config .: is a directory"},
      {"--out r --config none.json", "--config none.json: no such file"},
      {"--out file.txt", "--out file.txt: is not a folder"},
  };
  for (const auto& [args, what] : cases) {
    const ToolRun run = Run(args);
    EXPECT_EQ(run.status, 2) << args << "\n" << run.output;
    EXPECT_EQ(run.output, "onral-synth: usage error: " + what + " (see --help)\n") << args;
  }
  const ToolRun run = Run("--out r --config bad.json");
  EXPECT_EQ(run.status, 1) << run.output;
  EXPECT_EQ(
      run.output,
      "onral-synth: error: bad.json: key 'objects': expected a whole number in [0, 999], got -5\n");
  EXPECT_FALSE(fs::exists(dir_ / "r")) << "nothing is generated for a bad command line";
}

TEST_F(SynthTool, ValidFlagsGenerate) {
  const ToolRun run =
      Run("--out r --objects 1 --trials 1 --behaviors look --threads 1 --seed 0 --quiet");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "r" / "labels.csv"));
}

}  // namespace
}  // namespace onral::synth
