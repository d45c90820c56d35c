// The importers on the real published files (skipped when they are not on this machine).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "extract/dataset_import.h"
#include "extract/feature_table.h"
#include "fixtures.h"

namespace onral::extract {
namespace {

std::filesystem::path DatasetsDir() {
  const char* data_dir = std::getenv("DATA_DIR");
  for (const std::filesystem::path& candidate :
       {std::filesystem::path(data_dir ? data_dir : ""),
        std::filesystem::path(ONRAL_SOURCE_DIR) / ".." / "shared" / "datasets"}) {
    if (!candidate.empty() && std::filesystem::exists(candidate / "cy101" / "objects.txt"))
      return candidate;
  }
  return {};
}

bool Has(const ImportReport& report, const std::string& fragment) {
  for (const auto& line : report.summary)
    if (line.find(fragment) != std::string::npos) return true;
  return false;
}

TEST(PublishedDatasetsTest, Cy101) {
  const auto root = DatasetsDir();
  if (root.empty()) GTEST_SKIP() << "published datasets not found (set DATA_DIR)";
  const auto out = testing::Scratch("published_cy101");
  const auto report = ImportDataset({PublishedDataset::kCy101, root / "cy101", out});
  EXPECT_EQ(report.num_objects, 100);
  EXPECT_EQ(report.num_contexts, 48);
  EXPECT_EQ(report.num_attributes, 69);
  EXPECT_TRUE(Has(report, "hold_vibro.txt -> hold_vibro.csv: 499 rows, 498 kept"));
  EXPECT_TRUE(Has(report, "1 non-finite rows dropped: smallstuffedanimal_otter trial 3"));
  EXPECT_TRUE(Has(report, "smallstuffedanimal_otter_t3 (line 439: 64 columns, expected 71)"));
  EXPECT_TRUE(Has(report,
                  "grasp_fingers.txt -> grasp_fingers.csv: 541 rows, 499 kept, width 6; 41 "
                  "no_object rows skipped; 20 <family>_t1_<k> keys"));
  const auto color = ReadFeatureTable(out / "features" / "look_color.csv");
  EXPECT_EQ(color.num_rows(), 499u);
  EXPECT_EQ(color.num_features, 512u);
  const auto labels = ReadLabelTable(out / "labels.csv");
  EXPECT_EQ(labels.by_attribute.at("blue").size(), 100u);
}

TEST(PublishedDatasetsTest, Ispy32) {
  const auto root = DatasetsDir();
  if (root.empty()) GTEST_SKIP() << "published datasets not found (set DATA_DIR)";
  const auto out = testing::Scratch("published_ispy32");
  const auto report = ImportDataset({PublishedDataset::kIspy32, root / "ispy32", out});
  EXPECT_EQ(report.num_objects, 32);
  EXPECT_EQ(report.num_contexts, 19);
  EXPECT_TRUE(Has(report, "2621 unknown (0.0) values left out"));
  EXPECT_TRUE(Has(report, "press_position.txt is byte-identical to press_effort.txt"));
  EXPECT_EQ(ReadFeatureTable(out / "features" / "look_vgg.csv").num_features, 4096u);
}

}  // namespace
}  // namespace onral::extract
