#include "extract/visual_words.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace onral::extract {
namespace {

// Two tight clusters around (0, 0) and (10, 10).
DescriptorSet Clusters(std::uint64_t seed, int per_cluster) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0, 0.1f);
  DescriptorSet set;
  set.width = 2;
  for (int i = 0; i < per_cluster; ++i) {
    set.values.insert(set.values.end(), {noise(rng), noise(rng)});
    set.values.insert(set.values.end(), {10 + noise(rng), 10 + noise(rng)});
  }
  return set;
}

TEST(VisualWordsTest, MeanDescriptor) {
  DescriptorSet set{2, {1, 2, 3, 6}};
  EXPECT_EQ(MeanDescriptor(set), (std::vector<double>{2, 4}));
  EXPECT_EQ(MeanDescriptor(DescriptorSet{3, {}}), (std::vector<double>{0, 0, 0}));
}

TEST(VisualWordsTest, CodebookFindsClustersAndIsSeeded) {
  CodebookOptions options;
  options.num_words = 2;
  const DescriptorSet codebook = FitCodebook({Clusters(1, 50)}, options);
  ASSERT_EQ(codebook.num_rows(), 2u);
  std::vector<float> firsts = {codebook.values[0], codebook.values[2]};
  std::sort(firsts.begin(), firsts.end());
  EXPECT_NEAR(firsts[0], 0, 0.1);
  EXPECT_NEAR(firsts[1], 10, 0.1);
  EXPECT_EQ(FitCodebook({Clusters(1, 50)}, options).values, codebook.values);

  DescriptorSet query{2, {0.1f, 0, 9.9f, 10, 10, 10.2f, 10, 9.8f}};
  auto histogram = BagOfWords(query, codebook);
  std::sort(histogram.begin(), histogram.end());
  EXPECT_EQ(histogram, (std::vector<double>{0.25, 0.75}));
  EXPECT_THROW(FitCodebook({}, options), std::invalid_argument);
  options.num_words = 3;
  EXPECT_THROW(FitCodebook({DescriptorSet{2, {1, 1, 2, 2, 1, 1}}}, options), std::invalid_argument);
}

}  // namespace
}  // namespace onral::extract
