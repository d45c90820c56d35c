#include "plan/experiment_config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "plan/experiment_simulator.h"
#include "plan/onral_model.h"

namespace onral::plan {
namespace {

std::filesystem::path TmpDir() {
  const char* env = std::getenv("ONRAL_TEST_TMP");
  auto dir = std::filesystem::path(env ? env : "/tmp") / "experiment_config_test";
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(ExperimentConfig, ParsesKeysAndOverrides) {
  nlohmann::json j = {{"dataset", "cy101"}, {"strategy", "random-legal"}, {"attributes_per_query", 2},
                      {"costs", {{"look", 0.5}}},   {"seeds", {3, 4}},           {"solver", {{"max_iterations", 7}}}};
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
  EXPECT_FALSE(c.loop.learn.nested_fusion_weights) << "the loop's default (docs/experiments.md)";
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
