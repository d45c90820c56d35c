#include "learn/confusion.h"

#include <gtest/gtest.h>

namespace onral::learn {
namespace {

TEST(ConfusionTest, KappaOfHandComputedCase) {
  // n = 50, p_o = 35/50 = 0.7, p_e = (25*30 + 25*20) / 2500 = 0.5, kappa = 0.2 / 0.5 = 0.4.
  Confusion c{20, 5, 10, 15};
  EXPECT_DOUBLE_EQ(c.Kappa(), 0.4);
  EXPECT_DOUBLE_EQ(c.Accuracy(), 0.7);
}

TEST(ConfusionTest, KappaOfPerfectChanceAndInvertedClassifiers) {
  EXPECT_DOUBLE_EQ((Confusion{10, 0, 0, 30}).Kappa(), 1.0);
  EXPECT_DOUBLE_EQ((Confusion{5, 5, 5, 5}).Kappa(), 0.0);
  EXPECT_DOUBLE_EQ((Confusion{0, 10, 10, 0}).Kappa(), -1.0);
  // Undefined cases are 0: empty, and all of one class predicted and true (p_e = 1).
  EXPECT_DOUBLE_EQ(Confusion{}.Kappa(), 0.0);
  EXPECT_DOUBLE_EQ((Confusion{0, 0, 0, 7}).Kappa(), 0.0);
}

TEST(ConfusionTest, AddCountsTruthAgainstPrediction) {
  Confusion c;
  c.Add(true, true);
  c.Add(true, false);
  c.Add(true, false);
  c.Add(false, true);
  c.Add(false, false);
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fn, 2);
  EXPECT_EQ(c.fp, 1);
  EXPECT_EQ(c.tn, 1);
  Confusion s = c.Smoothed();
  EXPECT_EQ(s.tp, 2);
  EXPECT_EQ(s.fn, 3);
  EXPECT_EQ(s.fp, 2);
  EXPECT_EQ(s.tn, 2);
}

}  // namespace
}  // namespace onral::learn
