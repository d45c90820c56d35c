#include "learn/folds.h"

#include <gtest/gtest.h>

namespace onral::learn {
namespace {

std::map<std::string, bool> Labels(int positives, int negatives) {
  std::map<std::string, bool> labels;
  for (int i = 0; i < positives; ++i) labels["p" + std::to_string(i)] = true;
  for (int i = 0; i < negatives; ++i) labels["n" + std::to_string(i)] = false;
  return labels;
}

TEST(FoldsTest, StratifiedAndBalanced) {
  const auto folds = AssignObjectFolds(Labels(10, 15), {5, 7});
  std::vector<int> positives(5, 0), sizes(5, 0);
  for (const auto& [object, fold] : folds) {
    ASSERT_GE(fold, 0);
    ASSERT_LT(fold, 5);
    ++sizes[fold];
    positives[fold] += object[0] == 'p';
  }
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(sizes[k], 5);
    EXPECT_EQ(positives[k], 2);
  }
}

TEST(FoldsTest, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const auto labels = Labels(20, 20);
  EXPECT_EQ(AssignObjectFolds(labels, {5, 3}), AssignObjectFolds(labels, {5, 3}));
  EXPECT_NE(AssignObjectFolds(labels, {5, 3}), AssignObjectFolds(labels, {5, 4}));
}

TEST(FoldsTest, MoreFoldsThanObjectsIsLeaveOneOut) {
  const auto folds = AssignObjectFolds(Labels(2, 2), {10, 1});
  EXPECT_EQ(CountFolds(folds), 4);
}

TEST(FoldsTest, RejectsFewerThanTwoFolds) {
  try {
    AssignObjectFolds(Labels(2, 2), {1, 1});
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "FoldOptions::num_folds = 1. Violated constraint: >= 2");
  }
}

}  // namespace
}  // namespace onral::learn
