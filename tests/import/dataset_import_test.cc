#include "extract/dataset_import.h"

#include <gtest/gtest.h>

#include "common/csv.h"
#include "extract/feature_table.h"
#include "fixtures.h"

namespace onral::extract {
namespace {

using testing::Scratch;
using testing::Write;

bool HasLine(const ImportReport& report, const std::string& fragment) {
  for (const auto& line : report.summary) {
    if (line.find(fragment) != std::string::npos) return true;
  }
  return false;
}

// A CY101 in miniature with every quirk of the published release.
std::filesystem::path MiniCy101(const std::string& name) {
  const auto dir = Scratch(name);
  Write(dir / "objects.txt", "cone_1\ncone_2\nball\nno_object\n");
  Write(dir / "cy101_labels.csv",
        "object,words\ncone_1,\"red,  hard , cone\"\ncone_2,\"blue, cone\"\nball,\" "
        "soft,red\"\nno_object,\n");
  Write(dir / "action_costs.txt", "grasp 4.5\nlook 0.5\nlift 2.6\n");
  const auto features = dir / "sensorimotor_features";
  std::string haptics;
  for (int t = 1; t <= 5; ++t)
    haptics += "cone_t1_" + std::to_string(t) + ",1,2\n";  // alias of cone_1
  for (int t = 1; t <= 5; ++t) haptics += "cone_2_t" + std::to_string(t) + ",3,4\n";
  for (int t = 1; t <= 4; ++t)
    haptics += "ball_t" + std::to_string(t) + ",5,6\n";  // ball t5 missing
  haptics += "no_object_2_1,0,0\n";
  haptics += "mystery_t1,0,0\n";
  haptics += "ball_t5,NaN,NaN\n";
  haptics += "cone_2_t1,9\n";  // short row: dropped, reported
  Write(features / "lift_slow_haptics.txt", haptics);
  Write(features / "look_color.txt", "cone_1_t1,1,0,0\ncone_2_t1,0,1,0\nball_t1,0,0,1\n");
  return dir;
}

TEST(DatasetImportTest, Cy101QuirksAreHandledAndReported) {
  const auto src = MiniCy101("cy101_quirks");
  const auto out = Scratch("cy101_quirks_out");
  const auto report = ImportDataset({PublishedDataset::kCy101, src, out});
  EXPECT_EQ(report.num_objects, 3);
  EXPECT_EQ(report.num_contexts, 2);
  EXPECT_TRUE(HasLine(report, "'no_object' (recordings without an object) left out"));
  EXPECT_TRUE(
      HasLine(report, "lift_slow_haptics.txt -> lift_haptics.csv: 18 rows, 14 kept, width 2"));
  EXPECT_TRUE(HasLine(report, "1 no_object rows skipped"));
  EXPECT_TRUE(HasLine(report, "5 <family>_t1_<k> keys read as <family>_1 trial k"));
  EXPECT_TRUE(HasLine(report, "1 unknown keys skipped: mystery_t1 (line 16)"));
  EXPECT_TRUE(HasLine(report, "1 non-finite rows dropped: ball trial 5 (line 17)"));
  EXPECT_TRUE(HasLine(
      report, "1 rows of the wrong width dropped: cone_2_t1 (line 18: 2 columns, expected 3)"));
  EXPECT_TRUE(HasLine(report, "1 trials missing: ball trial 5"));
  EXPECT_TRUE(HasLine(report, "words had stray spaces, trimmed"));
  EXPECT_TRUE(HasLine(report, "action_costs.txt lacks"));

  const auto haptics = ReadFeatureTable(out / "features" / "lift_haptics.csv");
  EXPECT_EQ(haptics.num_rows(), 14u);
  EXPECT_EQ(haptics.num_features, 2u);
  bool found_alias = false;
  for (std::size_t i = 0; i < haptics.num_rows(); ++i) {
    if (haptics.object[i] == "cone_1" && haptics.trial[i] == 3)
      found_alias = haptics.row(i)[0] == 1.0;
  }
  EXPECT_TRUE(found_alias);

  const auto labels = ReadLabelTable(out / "labels.csv");
  EXPECT_TRUE(labels.by_attribute.at("hard").at("cone_1"));  // "  hard " trimmed
  EXPECT_FALSE(labels.by_attribute.at("hard").at("ball"));   // absent word = false
  EXPECT_TRUE(labels.by_attribute.at("soft").at("ball"));
  EXPECT_EQ(labels.by_attribute.at("red").count("no_object"), 0u);
  const std::string costs = ReadFile(out / "costs.csv");
  EXPECT_NE(costs.find("press,22\n"), std::string::npos);
  EXPECT_NE(costs.find("grasp,4.5\n"), std::string::npos);
}

TEST(DatasetImportTest, Cy101KeyParsing) {
  std::string object;
  int trial = 0;
  bool alias = false;
  ASSERT_TRUE(ParseCy101Key("can_red_bull_small_t4", &object, &trial, &alias));
  EXPECT_EQ(object, "can_red_bull_small");
  EXPECT_EQ(trial, 4);
  EXPECT_FALSE(alias);
  ASSERT_TRUE(ParseCy101Key("cone_t1_3", &object, &trial, &alias));
  EXPECT_EQ(object, "cone_1");
  EXPECT_EQ(trial, 3);
  EXPECT_TRUE(alias);
  EXPECT_FALSE(ParseCy101Key("can_red_bull_small_2_1", &object, &trial, &alias));
}

TEST(DatasetImportTest, NonNumberNamesFileLineAndField) {
  const auto src = MiniCy101("cy101_non_number");
  Write(src / "sensorimotor_features" / "look_color.txt", "cone_1_t1,1,0,0\ncone_2_t1,0,x1,0\n");
  try {
    ImportDataset({PublishedDataset::kCy101, src, Scratch("cy101_non_number_out")});
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (src / "sensorimotor_features" / "look_color.txt").string() +
                  ":2: field f1 (column 3): expected a number, got 'x1'");
  }
}

TEST(DatasetImportTest, EmptyFileIsAnError) {
  const auto src = MiniCy101("cy101_empty");
  Write(src / "sensorimotor_features" / "look_color.txt", "");
  try {
    ImportDataset({PublishedDataset::kCy101, src, Scratch("cy101_empty_out")});
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (src / "sensorimotor_features" / "look_color.txt").string() +
                  ": empty file (expected feature rows)");
  }
}

std::filesystem::path MiniIspy32(const std::string& name) {
  const auto dir = Scratch(name);
  Write(dir / "object_list.csv", "can,1\n ball ,2\nbox,3\n");
  Write(dir / "labels.csv", "predicate,1,2,3\nred,1.0,-1.0,0.0\nround,-1.0,1.0,1.0\n");
  Write(dir / "action_costs.txt", "look,0.8,0.8\nlift,2.5,11.1\n");
  const auto features = dir / "sensorimotor_features";
  std::string effort;
  for (int id = 1; id <= 3; ++id)
    for (int t = 1; t <= 5; ++t)
      effort += std::to_string(id) + "," + std::to_string(t) + ",0.5,1.5\n";
  Write(features / "lift_effort.txt", effort);
  Write(features / "lift_position.txt", effort);
  Write(features / "look_vgg.txt", "pics/can_1.JPG,0.1,0.2\npics/ball_1.JPG,0.3,0.4\n");
  Write(features / "look_vgg_ids.txt", "1,1\n2,1\n");
  return dir;
}

TEST(DatasetImportTest, Ispy32UnknownLabelsIdenticalFilesAndVggIds) {
  const auto src = MiniIspy32("ispy32_quirks");
  const auto out = Scratch("ispy32_quirks_out");
  const auto report = ImportDataset({PublishedDataset::kIspy32, src, out});
  EXPECT_EQ(report.num_objects, 3);
  EXPECT_EQ(report.num_contexts, 2);  // lift_haptics, look_vgg; lift_position loaded once
  EXPECT_TRUE(HasLine(report, "1 unknown (0.0) values left out"));
  EXPECT_TRUE(HasLine(report, "lift_position.txt is byte-identical to lift_effort.txt"));
  const auto labels = ReadLabelTable(out / "labels.csv");
  EXPECT_EQ(labels.by_attribute.at("red").count("box"), 0u);  // unknown: absent, not false
  EXPECT_FALSE(labels.by_attribute.at("red").at("ball"));     // " ball " trimmed
  const auto vgg = ReadFeatureTable(out / "features" / "look_vgg.csv");
  ASSERT_EQ(vgg.num_rows(), 2u);
  EXPECT_EQ(vgg.object[0], "ball");
  EXPECT_DOUBLE_EQ(vgg.row(0)[0], 0.3);
  EXPECT_TRUE(std::filesystem::exists(out / "features" / "lift_haptics.csv"));
  EXPECT_FALSE(std::filesystem::exists(out / "features" / "lift_position.csv"));
}

TEST(DatasetImportTest, Ispy32BadLabelValueIsAnError) {
  const auto src = MiniIspy32("ispy32_bad_label");
  Write(src / "labels.csv", "predicate,1,2,3\nred,1.0,2.0,0.0\n");
  try {
    ImportDataset({PublishedDataset::kIspy32, src, Scratch("ispy32_bad_label_out")});
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (src / "labels.csv").string() + ":2: field object 2: expected 1, -1 or 0, got 2.0");
  }
}

}  // namespace
}  // namespace onral::extract
