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
  EXPECT_EQ(ErrorOf(dir / "short.csv"), (dir / "short.csv").string() + ":3: expected 4 columns, got 3");
  Write(dir / "word.csv", "object,trial,f0\na,1,zero\n");
  EXPECT_EQ(ErrorOf(dir / "word.csv"),
            (dir / "word.csv").string() + ":2: field f0 (column 3): expected a number, got 'zero'");
  Write(dir / "nan.csv", "object,trial,f0\na,1,nan\n");
  EXPECT_EQ(ErrorOf(dir / "nan.csv"), (dir / "nan.csv").string() + ":2: field f0 (column 3): value is not finite");
  Write(dir / "empty.csv", "");
  EXPECT_EQ(ErrorOf(dir / "empty.csv"), (dir / "empty.csv").string() + ": empty file (expected a header row)");
  Write(dir / "header.csv", "name,trial,f0\n");
  EXPECT_EQ(ErrorOf(dir / "header.csv"), (dir / "header.csv").string() + ":1: expected header 'object,trial,f0,...'");
  Write(dir / "dup.csv", "object,trial,f0\na,1,0\na,1,1\n");
  EXPECT_EQ(ErrorOf(dir / "dup.csv"), (dir / "dup.csv").string() + ":3: duplicate row for object a trial 1");
  EXPECT_EQ(ErrorOf(dir / "missing.csv"), (dir / "missing.csv").string() + ": cannot open for reading");
}

TEST(LabelTableTest, RejectsValuesOtherThanZeroOrOne) {
  const auto dir = Scratch("label_table");
  Write(dir / "labels.csv", "object,attribute,value\na,red,1\nb,red,-1\n");
  try {
    ReadLabelTable(dir / "labels.csv");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), (dir / "labels.csv").string() + ":3: field value (column 3): expected 0 or 1");
  }
}

}  // namespace
}  // namespace onral::extract
