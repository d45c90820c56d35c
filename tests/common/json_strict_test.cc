#include "common/json_strict.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace onral {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseJsonStrictly(text, "c.json");
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "";
}

TEST(JsonStrictTest, ValidTextParses) {
  const nlohmann::json j =
      ParseJsonStrictly(R"({"a": 1, "b": {"a": 2}, "c": [{"a": 3}, {"a": 4}]})", "c.json");
  EXPECT_EQ(j["b"]["a"], 2);
  EXPECT_EQ(j["c"][1]["a"], 4);
}

TEST(JsonStrictTest, KeyGivenTwiceIsNamedWithItsPath) {
  EXPECT_EQ(ErrorOf(R"({"a": 1, "a": 2})"),
            "c.json: key 'a' appears twice (JSON keeps only the last one)");
  EXPECT_EQ(ErrorOf(R"({"solver": {"gap": 1, "gap": 2}})"),
            "c.json: key 'solver.gap' appears twice (JSON keeps only the last one)");
  EXPECT_EQ(ErrorOf(R"({"x": [{"k": 1, "k": 2}]})"),
            "c.json: key 'x[].k' appears twice (JSON keeps only the last one)");
}

TEST(JsonStrictTest, SyntaxErrorNamesLineAndColumn) {
  EXPECT_EQ(ErrorOf("{\"a\": 1,\n \"b\": }").rfind("c.json:2:7: not valid JSON: ", 0), 0u)
      << ErrorOf("{\"a\": 1,\n \"b\": }");
  EXPECT_EQ(ErrorOf("").rfind("c.json:1:1: not valid JSON: ", 0), 0u) << ErrorOf("");
}

}  // namespace
}  // namespace onral
