// The solver's parts on their own: the vector store, the scan cache, the sawtooth and the
// background pass, on hand-made data with hand-computed answers.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

#include "plan/solver/background_pass.h"
#include "plan/solver/sawtooth.h"
#include "plan/solver/scan_cache.h"
#include "plan/solver/vector_store.h"

namespace onral::plan::solver_internal {
namespace {

TEST(VectorStore, AddDropsDominatedVectorsAndKeepsTheOrder) {
  VectorStore store;
  store.set_size(2);
  store.Add({1, 0}, 7);
  store.Add({0, 1}, 8);
  store.Add({0.5, 0.5}, 9);  // dominated by neither: kept
  ASSERT_EQ(store.count(), 3);
  store.Add({0.5, 0.25}, 10);  // dominated by {0.5, 0.5}: not added
  EXPECT_EQ(store.count(), 3);
  store.Add({1, 1}, 11);  // dominates all three
  ASSERT_EQ(store.count(), 1);
  EXPECT_EQ(store.action(0), 11);
  EXPECT_EQ(store.serials(), std::vector<long>({3}));  // the fourth vector never got one
  EXPECT_EQ(store.next_serial(), 4);
  EXPECT_EQ(store.FirstFrom(3), 0);
  EXPECT_EQ(store.FirstFrom(4), 1);
}

TEST(VectorStore, BestTakesTheFirstOfEquals) {
  VectorStore store;
  store.set_size(2);
  const std::vector<std::vector<double>> vectors = {{0, 2}, {2, 0}, {1, 1}, {2, 0}, {0, 0}};
  for (std::size_t k = 0; k < vectors.size(); ++k)
    store.Append(vectors[k].data(), static_cast<int>(k));
  const double b[2] = {0.75, 0.25};
  int best = -1;
  EXPECT_DOUBLE_EQ(store.Best(b, &best), 1.5);
  EXPECT_EQ(best, 1);
  EXPECT_DOUBLE_EQ(store.BestFrom(b, 2, &best), 1.5);
  EXPECT_EQ(best, 3);
  const double* beliefs[3] = {b, b, b};
  int many[3];
  double values[3];
  std::vector<double> scratch;
  store.BestAt(beliefs, 3, many, values, &scratch);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(many[j], 1);
    EXPECT_EQ(values[j], 1.5);
  }
}

TEST(ScanCache, RemembersTheBestVectorAndScansOnlyNewerOnes) {
  VectorStore store;
  store.set_size(2);
  const std::vector<std::vector<double>> old = {{1, 0}, {0, 1}, {0.5, 0.5}, {0.2, 0.2}};
  for (const auto& v : old) store.Append(v.data(), 0);
  ScanCache cache(16);
  const double b[2] = {0.5, 0.5};
  const std::uint64_t key = BeliefKey(0, b, 2);
  int best = -1;
  double value = 0;
  EXPECT_FALSE(cache.CachedBest(store, key, b, &best, &value));  // never seen
  cache.Remember(store, key, 0, 0.5);  // the first of the three equal to 0.5
  ASSERT_TRUE(cache.CachedBest(store, key, b, &best, &value));
  EXPECT_EQ(best, 0);
  EXPECT_EQ(value, 0.5);
  const double high[2] = {3, 3};
  store.Append(high, 1);  // newer and better at b
  ScanCache::Hit hit;
  ASSERT_TRUE(cache.Lookup(store, key, &hit));
  EXPECT_EQ(hit.first, 4);  // only the vector added since needs a scan
  EXPECT_EQ(hit.kept, 0);
  ASSERT_TRUE(ScanCache::ScanNewer(store, b, hit, &best, &value));
  EXPECT_EQ(best, 4);
  EXPECT_EQ(value, 3);
  EXPECT_FALSE(ScanCache().CachedBest(store, key, b, &best, &value));  // off
}

TEST(SawtoothBound, APointLowersTheBoundBetweenTheCorners) {
  SawtoothBound upper;
  upper.Init({10, 20}, -1);
  const double mid[2] = {0.5, 0.5};
  EXPECT_EQ(upper.Excess(mid, nullptr, 1, 0), 0);  // no points: the corners' plane
  upper.Improve({0.5, 0.5}, 12);                   // 3 below the plane's 15
  ASSERT_EQ(upper.num_points(), 1u);
  EXPECT_DOUBLE_EQ(upper.Excess(mid, nullptr, 1, 0), -3);
  const double near_corner[2] = {0.9, 0.1};  // phi = min(0.9 / 0.5, 0.1 / 0.5) = 0.2
  EXPECT_DOUBLE_EQ(upper.Excess(near_corner, nullptr, 1, 0), -0.6);
  upper.Improve({0, 1}, 14);  // a corner: the point is re-expressed against the new plane
  EXPECT_EQ(upper.corner()[1], 14);
  EXPECT_EQ(upper.num_points(), 0u);  // 12 is not below the new plane's 12
}

TEST(SawtoothBound, TheFactoredScanAgreesWithTheGeneralOne) {
  SawtoothBound general, factored;
  const std::vector<double> corner = {4, 3, 2, 1};
  general.Init(corner, -1);
  factored.Init(corner, 2);
  const std::vector<double> point = {0.42, 0.18, 0.28, 0.12};  // product of (0.3, 0.4)
  general.Improve(point, 1);
  factored.Improve(point, 1);
  const double b[4] = {0.24, 0.36, 0.16, 0.24};  // product of (0.6, 0.4)
  const double marginals[2] = {0.6, 0.4};
  EXPECT_NEAR(factored.Excess(b, marginals, 1, 0), general.Excess(b, nullptr, 1, 0), 1e-12);
  EXPECT_LT(general.Excess(b, nullptr, 1, 0), 0);
}

TEST(BackgroundPass, RethrowsWhereItIsFinished) {
  BackgroundPass pass;
  pass.Start([](const std::atomic<bool>&) { throw std::runtime_error("grid failed"); }, true);
  EXPECT_THROW(pass.Finish(), std::runtime_error);
  EXPECT_TRUE(pass.done());
}

TEST(BackgroundPass, WithoutAThreadTheWorkRunsAtFinish) {
  int runs = 0;
  BackgroundPass pass;
  pass.Start([&](const std::atomic<bool>&) { ++runs; }, false);
  EXPECT_EQ(runs, 0);
  EXPECT_FALSE(pass.done());
  pass.Finish();
  EXPECT_EQ(runs, 1);
}

TEST(BackgroundPass, TheDestructorStopsTheWork) {
  std::atomic<bool> saw_stop{false};
  {
    BackgroundPass pass;
    pass.Start(
        [&](const std::atomic<bool>& stop) {
          while (!stop) {
          }
          saw_stop = true;
        },
        true);
  }
  EXPECT_TRUE(saw_stop);
}

}  // namespace
}  // namespace onral::plan::solver_internal
