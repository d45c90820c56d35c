#include "common/csv.h"

#include <gtest/gtest.h>

namespace onral {
namespace {

TEST(CsvReaderTest, ReadsQuotedFieldsAndLineNumbers) {
  auto reader = CsvReader::FromString("a,b\n\n\"x, y\",\"say \"\"hi\"\"\"\r\n3,4", "t.csv");
  ASSERT_TRUE(reader.Next());
  EXPECT_EQ(reader.line(), 1);
  ASSERT_TRUE(reader.Next());
  EXPECT_EQ(reader.line(), 3);
  ASSERT_EQ(reader.size(), 2u);
  EXPECT_EQ(reader.field(0), "x, y");
  EXPECT_EQ(reader.field(1), "say \"hi\"");
  ASSERT_TRUE(reader.Next());
  EXPECT_EQ(reader.line(), 4);
  EXPECT_DOUBLE_EQ(reader.Number(1, "b"), 4.0);
  EXPECT_FALSE(reader.Next());
}

TEST(CsvReaderTest, NumberErrorNamesFileLineAndField) {
  auto reader = CsvReader::FromString("1,2\n1,abc\n", "f.csv");
  ASSERT_TRUE(reader.Next());
  ASSERT_TRUE(reader.Next());
  try {
    reader.Number(1, "f0");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "f.csv:2: field f0 (column 2): expected a number, got 'abc'");
  }
}

TEST(CsvReaderTest, ParsesExponentsWithLeadingZerosAndPlus) {
  double value = 0;
  EXPECT_TRUE(ParseDouble("1.08424E-005", &value));
  EXPECT_DOUBLE_EQ(value, 1.08424e-5);
  EXPECT_TRUE(ParseDouble(" +2 ", &value));
  EXPECT_DOUBLE_EQ(value, 2.0);
  EXPECT_FALSE(ParseDouble("", &value));
  EXPECT_FALSE(ParseDouble("1x", &value));
}

TEST(CsvReaderTest, UnterminatedQuoteFails) {
  auto reader = CsvReader::FromString("a,\"b\n", "q.csv");
  EXPECT_THROW(reader.Next(), InputError);
}

}  // namespace
}  // namespace onral
