#include "extract/feature_table.h"

#include <gtest/gtest.h>

#include "common/csv.h"
#include "fixtures.h"

namespace onral::extract {
namespace {

using testing::Scratch;
using testing::Write;

std::string ErrorOf(const std::filesystem::path& path) {
  try {
    ReadFeatureTable(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "no error";
}

TEST(FeatureTableTest, RoundTripsWithFullPrecision) {
  FeatureTable table;
  table.AddRow("cup, blue", 1, std::vector<double>{0.1, 1.0 / 3.0});
  table.AddRow("ball", 2, std::vector<double>{-1e-300, 7});
  const auto path = Scratch("feature_table_round_trip") / "look_color.csv";
  WriteFeatureTable(path, table);
  const auto read = ReadFeatureTable(path);
  EXPECT_EQ(read.object, table.object);
  EXPECT_EQ(read.trial, table.trial);
  EXPECT_EQ(read.values, table.values);
}

TEST(FeatureTableTest, MalformedInputNamesFileLineAndField) {
  const auto dir = Scratch("feature_table_malformed");
  Write(dir / "short.csv", "object,trial,f0,f1\na,1,0.5,1\nb,1,0.5\n");
  EXPECT_EQ(ErrorOf(dir / "short.csv"),
            (dir / "short.csv").string() + ":3: expected 4 columns, got 3");
  Write(dir / "word.csv", "object,trial,f0\na,1,zero\n");
  EXPECT_EQ(ErrorOf(dir / "word.csv"),
            (dir / "word.csv").string() + ":2: field f0 (column 3): expected a number, got 'zero'");
  Write(dir / "nan.csv", "object,trial,f0\na,1,nan\n");
  EXPECT_EQ(ErrorOf(dir / "nan.csv"),
            (dir / "nan.csv").string() + ":2: field f0 (column 3): value is not finite");
  Write(dir / "empty.csv", "");
  EXPECT_EQ(ErrorOf(dir / "empty.csv"),
            (dir / "empty.csv").string() + ": empty file (expected a header row)");
  Write(dir / "header.csv", "name,trial,f0\n");
  EXPECT_EQ(ErrorOf(dir / "header.csv"),
            (dir / "header.csv").string() + ":1: expected header 'object,trial,f0,...'");
  Write(dir / "dup.csv", "object,trial,f0\na,1,0\na,1,1\n");
  EXPECT_EQ(ErrorOf(dir / "dup.csv"),
            (dir / "dup.csv").string() + ":3: duplicate row for object a trial 1 (also at line 2)");
  EXPECT_EQ(ErrorOf(dir / "missing.csv"),
            (dir / "missing.csv").string() + ": cannot open for reading");
}

TEST(FeatureTableTest, RejectsBadTrialNumbers) {
  const auto dir = Scratch("feature_table_trials");
  for (const std::string trial : {"-1", "99999999999", "2147483648", "1.5", "1e3", "x", ""}) {
    Write(dir / "t.csv", "object,trial,f0\na,1,0\nb," + trial + ",1\n");
    EXPECT_EQ(ErrorOf(dir / "t.csv"), (dir / "t.csv").string() +
                                          ":3: field trial (column 2): expected a trial number "
                                          "0..2147483647, got '" +
                                          trial + "'");
  }
  Write(dir / "t.csv", "object,trial,f0\na,2147483647,0\n");
  EXPECT_EQ(ReadFeatureTable(dir / "t.csv").trial, std::vector<int>{2147483647});
}

TEST(FeatureTableTest, RejectsBadHeadersAndHeaderOnlyFiles) {
  const auto dir = Scratch("feature_table_headers");
  Write(dir / "dup.csv", "object,trial,f0,f1,f0\na,1,0,0,0\n");
  EXPECT_EQ(ErrorOf(dir / "dup.csv"),
            (dir / "dup.csv").string() + ":1: duplicate column name 'f0' (columns 3 and 5)");
  Write(dir / "dup2.csv", "object,trial,trial\na,1,0\n");
  EXPECT_EQ(ErrorOf(dir / "dup2.csv"),
            (dir / "dup2.csv").string() + ":1: duplicate column name 'trial' (columns 2 and 3)");
  Write(dir / "unnamed.csv", "object,trial,f0,\na,1,0,0\n");
  EXPECT_EQ(ErrorOf(dir / "unnamed.csv"),
            (dir / "unnamed.csv").string() + ":1: column 4 of the header has no name");
  Write(dir / "narrow.csv", "object,trial\na,1\n");
  EXPECT_EQ(ErrorOf(dir / "narrow.csv"),
            (dir / "narrow.csv").string() +
                ":1: header has no feature columns (expected 'object,trial,f0,...')");
  Write(dir / "header_only.csv", "object,trial,f0,f1\n");
  EXPECT_EQ(
      ErrorOf(dir / "header_only.csv"),
      (dir / "header_only.csv").string() + ":1: a header and no rows (expected one row per trial)");
  std::filesystem::create_directories(dir / "folder.csv");
  EXPECT_EQ(ErrorOf(dir / "folder.csv"),
            (dir / "folder.csv").string() + ": is a directory, expected a CSV file");
  Write(dir / "inf.csv", "object,trial,f0,f1\na,1,0,-inf\n");
  EXPECT_EQ(ErrorOf(dir / "inf.csv"),
            (dir / "inf.csv").string() + ":2: field f1 (column 4): value is not finite");
  Write(dir / "wide.csv", "object,trial,f0\na,1,0\na,2,0,1\n");
  EXPECT_EQ(ErrorOf(dir / "wide.csv"),
            (dir / "wide.csv").string() + ":3: expected 3 columns, got 4");
}

TEST(FeatureTableTest, ReadsByteOrderMarkAndCrlfAsPlainText) {
  const auto dir = Scratch("feature_table_bom");
  Write(dir / "bom.csv", "\xEF\xBB\xBFobject,trial,f0\r\na,1,0.5\r\nb,2,-1\r\n");
  const auto table = ReadFeatureTable(dir / "bom.csv");
  EXPECT_EQ(table.object, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(table.trial, (std::vector<int>{1, 2}));
  EXPECT_EQ(table.values, (std::vector<double>{0.5, -1}));
}

std::string LabelErrorOf(const std::filesystem::path& path) {
  try {
    ReadLabelTable(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "no error";
}

TEST(LabelTableTest, ContradictoryLabelsNameBothLines) {
  const auto dir = Scratch("label_table_contradiction");
  Write(dir / "labels.csv", "object,attribute,value\ncup,red,1\nball,red,0\ncup,red,0\n");
  EXPECT_EQ(
      LabelErrorOf(dir / "labels.csv"),
      (dir / "labels.csv").string() + ":4: object cup attribute red is 0 here but 1 at line 2");
  // The same label twice is not a contradiction.
  Write(dir / "labels.csv", "object,attribute,value\ncup,red,1\ncup,red,1\n");
  EXPECT_TRUE(ReadLabelTable(dir / "labels.csv").by_attribute.at("red").at("cup"));
  Write(dir / "labels.csv", "object,attribute,value\ncup,../red,1\n");
  EXPECT_EQ(LabelErrorOf(dir / "labels.csv"),
            (dir / "labels.csv").string() +
                ":2: field attribute (column 2): '../red' is not a plain name (no '/', '\\', ',', "
                "quote, line break, "
                "'.' or '..'; it names a models/ folder)");
  Write(dir / "labels.csv", "\xEF\xBB\xBFobject,attribute,value\r\ncup,red,1\r\n");
  EXPECT_TRUE(ReadLabelTable(dir / "labels.csv").by_attribute.at("red").at("cup"));
  std::filesystem::remove(dir / "labels.csv");
  std::filesystem::create_directories(dir / "labels.csv");
  EXPECT_EQ(LabelErrorOf(dir / "labels.csv"),
            (dir / "labels.csv").string() + ": is a directory, expected a CSV file");
}

TEST(LabelTableTest, RejectsValuesOtherThanZeroOrOne) {
  const auto dir = Scratch("label_table");
  Write(dir / "labels.csv", "object,attribute,value\na,red,1\nb,red,-1\n");
  try {
    ReadLabelTable(dir / "labels.csv");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / "labels.csv").string() + ":3: field value (column 3): expected 0 or 1");
  }
}

}  // namespace
}  // namespace onral::extract
