#include "common/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

namespace onral {
namespace {

TEST(ParallelTest, RunsEveryJobOnce) {
  for (int threads : {1, 2, 4, 0}) {
    std::vector<std::atomic<int>> runs(1000);
    RunParallel(runs.size(), threads, [&](std::size_t i) { ++runs[i]; });
    for (std::size_t i = 0; i < runs.size(); ++i)
      ASSERT_EQ(runs[i].load(), 1) << "job " << i << ", threads " << threads;
  }
  RunParallel(0, 4, [](std::size_t) { FAIL() << "no job to run"; });
}

// A throwing job reaches the caller as its exception (it used to end the process through
// std::terminate); later jobs are not started, and with several failures the
// lowest-numbered one comes out whatever the timing.
TEST(ParallelTest, ExceptionOfTheLowestFailedJobIsRethrown) {
  for (int threads : {1, 2, 4, 8}) {
    for (int repeat = 0; repeat < 20; ++repeat) {
      std::atomic<int> started{0};
      try {
        RunParallel(10000, threads, [&](std::size_t i) {
          ++started;
          if (i == 37 || i == 38 || i == 500) throw std::runtime_error("job " + std::to_string(i));
        });
        FAIL() << "no exception";
      } catch (const std::runtime_error& error) {
        EXPECT_EQ(std::string(error.what()), "job 37") << "threads " << threads;
      }
      EXPECT_LT(started.load(), 10000) << "jobs kept starting after the failure";
    }
  }
}

TEST(ParallelTest, ThreadCount) {
  EXPECT_EQ(ParallelThreads(10, 4), 4);
  EXPECT_EQ(ParallelThreads(3, 4), 3);
  EXPECT_EQ(ParallelThreads(0, 4), 1);
  EXPECT_EQ(ParallelThreads(10, -5), ParallelThreads(10, 0));
  EXPECT_GE(ParallelThreads(10, 0), 1);
}

}  // namespace
}  // namespace onral
