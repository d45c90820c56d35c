#include "common/csv.h"

#include <gtest/gtest.h>

#include <limits>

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

// Integers beyond long's range (or infinite) are an input error, not a wrapped value.
TEST(CsvReaderTest, IntegerOutOfRangeFails) {
  auto reader = CsvReader::FromString(
      "1e308,inf,-inf,9223372036854775808,-9223372036854775808,42\n", "big.csv");
  ASSERT_TRUE(reader.Next());
  for (std::size_t i = 0; i < 4; ++i)
    EXPECT_THROW(reader.Integer(i, "n"), InputError) << "column " << i + 1;
  EXPECT_EQ(reader.Integer(4, "n"), std::numeric_limits<long>::min());
  EXPECT_EQ(reader.Integer(5, "n"), 42);
  try {
    reader.Integer(0, "trial");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "big.csv:1: field trial (column 1): integer out of range, got '1e308'");
  }
}

TEST(CsvReaderTest, UnterminatedQuoteFails) {
  auto reader = CsvReader::FromString("a,\"b\n", "q.csv");
  EXPECT_THROW(reader.Next(), InputError);
}

}  // namespace
}  // namespace onral
