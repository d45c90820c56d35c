// Determinism (same seed => byte-identical files, whatever the thread count or order) and
// incremental generation (new trials only, existing files untouched unless forced).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>

#include "common/atomic_file.h"
#include "data/synth/recording_generator.h"
#include "data/synth/synth_config.h"
#include "tests/testing/scratch.h"

namespace onral::synth {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path path = onral::testing::ScratchRoot() / "synth_generator_test" / name;
  fs::remove_all(path);
  return path;
}

// Relative path -> bytes of every file below `root`.
std::map<std::string, std::string> Snapshot(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file())
      files[fs::relative(entry.path(), root).string()] = ReadFile(entry.path());
  }
  return files;
}

GeneratorOptions Small(const fs::path& out) {
  GeneratorOptions options;
  options.out_dir = out;
  options.num_objects = 3;
  options.num_trials = 2;
  options.behaviors = {Behavior::kLook, Behavior::kGrasp, Behavior::kShake, Behavior::kDrop};
  return options;
}

TEST(GeneratorTest, SameSeedGivesIdenticalBytesWithAnyThreadCount) {
  GeneratorOptions one = Small(Scratch("one_thread"));
  GeneratorOptions three = Small(Scratch("three_threads"));
  three.threads = 3;
  const GeneratorResult result = GenerateRecordings(one);
  GenerateRecordings(three);
  EXPECT_EQ(result.trials_written, 3u * 4u * 2u);
  const auto a = Snapshot(one.out_dir), b = Snapshot(three.out_dir);
  EXPECT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b);
  // 3 objects x (look 3 frames + cloud; grasp 6 frames + 4; shake, drop 6 + 3) x 2 trials
  // + 3 (labels, properties, synth.json) + the backgrounds: one per object for look, one for
  // the workspace camera.
  EXPECT_EQ(a.size(), 3u * 2u * (4u + 10u + 9u + 9u) + 3u + 3u + 1u);
  EXPECT_TRUE(a.count("obj_002/grasp/trial_2/fingers.csv"));
  EXPECT_TRUE(a.count("background.png"));
  EXPECT_TRUE(a.count("obj_003/look/background.png"));
  EXPECT_TRUE(a.count("labels.csv"));

  // Another seed changes the recordings.
  GeneratorOptions other = Small(Scratch("other_seed"));
  other.seed = 2;
  GenerateRecordings(other);
  EXPECT_NE(Snapshot(other.out_dir).at("obj_001/drop/trial_1/audio.wav"),
            a.at("obj_001/drop/trial_1/audio.wav"));
}

TEST(GeneratorTest, PartialGenerationGivesTheSameBytes) {
  GeneratorOptions full = Small(Scratch("full"));
  GenerateRecordings(full);
  // Only shake, only object 1..2, only trial 1: the same files as the full run.
  GeneratorOptions part = Small(Scratch("part"));
  part.behaviors = {Behavior::kShake};
  part.num_objects = 2;
  part.num_trials = 1;
  GenerateRecordings(part);
  const auto a = Snapshot(full.out_dir), b = Snapshot(part.out_dir);
  for (const auto& [name, bytes] : b) {
    if (name == "labels.csv" || name == "properties.csv") continue;
    ASSERT_TRUE(a.count(name)) << name;
    EXPECT_EQ(a.at(name), bytes) << name;
  }
}

TEST(GeneratorTest, MoreTrialsWritesOnlyTheNewOnes) {
  GeneratorOptions options = Small(Scratch("incremental"));
  GenerateRecordings(options);
  const fs::path old_file = options.out_dir / "obj_001/shake/trial_1/audio.wav";
  const auto old_time = fs::last_write_time(old_file);
  const auto old_labels_time = fs::last_write_time(options.out_dir / "labels.csv");
  const auto before = Snapshot(options.out_dir);

  options.num_trials = 3;
  const GeneratorResult result = GenerateRecordings(options);
  EXPECT_EQ(result.trials_written, 3u * 4u);
  EXPECT_EQ(result.trials_skipped, 3u * 4u * 2u);
  EXPECT_EQ(fs::last_write_time(old_file), old_time);
  EXPECT_EQ(fs::last_write_time(options.out_dir / "labels.csv"), old_labels_time);
  const auto after = Snapshot(options.out_dir);
  for (const auto& [name, bytes] : before) EXPECT_EQ(after.at(name), bytes) << name;
  EXPECT_TRUE(after.count("obj_003/drop/trial_3/haptics.csv"));

  // A lost file is restored with the same bytes; the rest of its trial stays.
  const std::string lost = "obj_002/look/trial_1/cloud.pcd";
  fs::remove(options.out_dir / lost);
  const GeneratorResult repair = GenerateRecordings(options);
  EXPECT_EQ(repair.trials_written, 1u);
  EXPECT_EQ(repair.files_written, 1u);
  EXPECT_EQ(ReadFile(options.out_dir / lost), before.at(lost));

  // --force rewrites everything (same bytes).
  options.force = true;
  const GeneratorResult forced = GenerateRecordings(options);
  EXPECT_EQ(forced.trials_written, 3u * 4u * 3u);
  EXPECT_TRUE(Snapshot(options.out_dir) == after);
}

TEST(GeneratorTest, RefusesToMixSeedsInOneFolder) {
  GeneratorOptions options = Small(Scratch("mixed"));
  options.num_trials = 1;
  options.behaviors = {Behavior::kLook};
  GenerateRecordings(options);
  options.seed = 5;
  try {
    GenerateRecordings(options);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "synth.json: the recordings there were generated with another seed"),
              std::string::npos)
        << e.what();
  }
  options.force = true;
  EXPECT_NO_THROW(GenerateRecordings(options));
}

TEST(GeneratorTest, ConfigSetsOptionsAndNamesBadKeys) {
  GeneratorOptions options;
  ApplyConfigText(R"({"objects": 4, "trials": 2, "seed": 9, "behaviors": ["look", "tap"],
                      "render": {"width": 80, "height": 60},
                      "extra_objects": [{"name": "red_can", "color": "red", "material": "metal",
                                         "shape": "cylinder", "container": true, "fill": "full",
                                         "contents": "liquid"}]})",
                  "test.json", options);
  EXPECT_EQ(options.num_objects, 4);
  EXPECT_EQ(options.num_trials, 2);
  EXPECT_EQ(options.seed, 9u);
  EXPECT_EQ(options.behaviors, (std::vector<Behavior>{Behavior::kLook, Behavior::kTap}));
  EXPECT_EQ(options.render.camera.width, 80);
  ASSERT_EQ(options.extra_objects.size(), 1u);
  const ObjectProperties& can = options.extra_objects[0];
  EXPECT_EQ(can.color, "red");
  EXPECT_EQ(can.material, Material::kMetal);
  EXPECT_EQ(can.fill, Fill::kFull);
  EXPECT_GT(can.contents_mass_kg, 0.0);
  options.out_dir = "x";
  EXPECT_EQ(ListObjects(options).size(), 5u);
  EXPECT_EQ(ListObjects(options).back().name, "red_can");

  try {
    ApplyConfigText(R"({"object": 3})", "bad.json", options);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "bad.json: unknown key 'object'");
  }
  try {
    ApplyConfigText(R"({"behaviors": ["lick"]})", "bad.json", options);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: behaviors: unknown behavior 'lick'"),
              std::string::npos);
  }
  GeneratorOptions invalid;
  invalid.out_dir = "x";
  invalid.num_trials = 0;
  try {
    invalid.Validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "GeneratorOptions::num_trials must be in [1, 9999]");
  }
}

}  // namespace
}  // namespace onral::synth
