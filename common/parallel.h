#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace onral {

/// The threads RunParallel() uses for `count` jobs: num_threads (0: one per core), at most
/// count, at least 1.
inline int ParallelThreads(std::size_t count, int num_threads) {
  const int threads = num_threads > 0 ? num_threads : static_cast<int>(std::thread::hardware_concurrency());
  return std::max(1, std::min<int>(threads, static_cast<int>(count)));
}

/// Runs job(0) .. job(count - 1) on ParallelThreads(count, num_threads) threads, the calling
/// thread among them; returns when all are done. Jobs are handed out in index order, so a
/// job's result must not depend on which thread runs it.
template <typename Job>
void RunParallel(std::size_t count, int num_threads, Job job) {
  const int threads = ParallelThreads(count, num_threads);
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < count; i = next++) job(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& thread : pool) thread.join();
}

}  // namespace onral
