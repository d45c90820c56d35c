#include "plan/alpha_vectors.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/testing/scratch.h"

namespace onral::plan {
namespace {

std::string TmpDir() { return onral::testing::ScratchRoot().string(); }

TEST(AlphaVectors, BestActionAndValue) {
  AlphaVectors policy{2, {{0, {1.0, 0.0}}, {1, {0.0, 1.0}}, {2, {0.6, 0.6}}}};
  EXPECT_EQ(BestAction(policy, {0.9, 0.1}), 0);
  EXPECT_EQ(BestAction(policy, {0.5, 0.5}), 2);
  EXPECT_DOUBLE_EQ(PolicyValue(policy, {0.2, 0.8}), 0.8);
}

TEST(AlphaVectors, FileRoundTripIsExact) {
  AlphaVectors policy{3, {{4, {0.1, -2.0 / 3.0, 1e-17}}, {0, {19.370873377284, 0, -300}}}};
  const std::string path = TmpDir() + "/plan_policy.alpha";
  WriteAlphaFile(path, policy);
  AlphaVectors read = ReadAlphaFile(path, 3);
  ASSERT_EQ(read.vectors.size(), 2u);
  EXPECT_EQ(read.vectors[0].action, 4);
  EXPECT_EQ(read.vectors[0].values, policy.vectors[0].values);
  EXPECT_EQ(read.vectors[1].values, policy.vectors[1].values);
}

TEST(AlphaVectors, MalformedLinesAreNamed) {
  EXPECT_THROW(ParseAlpha("", "p.alpha"), std::runtime_error);
  try {
    ParseAlpha("# c\n0 1 2\n1 3\n", "p.alpha");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "p.alpha:3: expected 2 values, got 1");
  }
  try {
    ParseAlpha("x 1 2\n", "p.alpha");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "p.alpha:1: expected an action index, got 'x'");
  }
  try {
    ParseAlpha("0 1 2\n", "p.alpha", 3);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "p.alpha:1: expected 3 values, got 2");
  }
}

std::string AlphaErrorOf(const std::string& text, int num_states, int num_actions) {
  try {
    ParseAlpha(text, "p.alpha", num_states, num_actions);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

TEST(AlphaVectors, IndicesAndValuesOutsideTheModelAreNamed) {
  // Tiger has 2 states and 3 actions.
  EXPECT_EQ(AlphaErrorOf("0 1 1\n2 0 0\n", 2, 3), "no error");
  EXPECT_EQ(AlphaErrorOf("0 1 1\n3 1 1\n", 2, 3),
            "p.alpha:2: action index 3 is out of range (the model has 3 actions, 0 to 2)");
  EXPECT_EQ(AlphaErrorOf("-1 1 1\n", 2, 3), "p.alpha:1: expected an action index, got '-1'");
  EXPECT_EQ(AlphaErrorOf("99999999999 1 1\n", 2, 3),
            "p.alpha:1: expected an action index, got '99999999999'");
  EXPECT_EQ(AlphaErrorOf("0 nan 1\n", 2, 3), "p.alpha:1: value nan is not finite");
  EXPECT_EQ(AlphaErrorOf("0 1 -inf\n", 2, 3), "p.alpha:1: value -inf is not finite");
  EXPECT_EQ(AlphaErrorOf("0 1 1e999\n", 2, 3), "p.alpha:1: expected a number, got '1e999'");
  // A binary file's bytes are shown escaped and cut, never raw.
  EXPECT_EQ(AlphaErrorOf(std::string("\x7f"
                                     "ELF\x02\x01\n",
                                     6),
                         2, 3),
            "p.alpha:1: expected an action index, got '\\x7fELF\\x02\\x01'");
  EXPECT_EQ(AlphaErrorOf("0 " + std::string(40, 'z') + "\n", 2, 3),
            "p.alpha:1: expected a number, got '" + std::string(32, 'z') + "...'");
  EXPECT_EQ(AlphaErrorOf("# states 1 vectors 9\n0 1 1 1\n", 2, 3),
            "p.alpha:2: expected 2 values, got 3");
  EXPECT_EQ(AlphaErrorOf("# states 2 vectors 1\n", 2, 3), "p.alpha: no alpha vector");
}

TEST(AlphaVectors, ADirectoryOrMissingFileIsNamed) {
  const std::string dir = TmpDir();
  try {
    ReadAlphaFile(dir, 2, 3);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), dir + ": is a directory");
  }
  try {
    ReadAlphaFile(dir + "/plan_no_such.alpha", 2, 3);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/plan_no_such.alpha: cannot open");
  }
}

TEST(AlphaVectors, SarsopPolicyXml) {
  AlphaVectors policy{2, {{1, {0.5, -1.0}}}};
  std::string xml = FormatSarsopPolicy(policy, "tiger.pomdp");
  EXPECT_NE(xml.find("<AlphaVector vectorLength=\"2\" numObsValue=\"1\" numVectors=\"1\">"),
            std::string::npos);
  EXPECT_NE(xml.find("<Vector action=\"1\" obsValue=\"0\">0.5 -1 </Vector>"), std::string::npos);
  EXPECT_NE(xml.find("model=\"tiger.pomdp\""), std::string::npos);
  // A model path with XML's special characters stays one well-formed attribute.
  EXPECT_NE(FormatSarsopPolicy(policy, "a&b \"<c>\".pomdp")
                .find("model=\"a&amp;b &quot;&lt;c&gt;&quot;.pomdp\""),
            std::string::npos);
}

}  // namespace
}  // namespace onral::plan
