#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

namespace onral {

/// The threads RunParallel() uses for `count` jobs: num_threads (0: one per core), at most
/// count, at least 1.
inline int ParallelThreads(std::size_t count, int num_threads) {
  const int threads =
      num_threads > 0 ? num_threads : static_cast<int>(std::thread::hardware_concurrency());
  return static_cast<int>(
      std::max<std::size_t>(1, std::min<std::size_t>(std::max(threads, 1), count)));
}

/// Runs job(0) .. job(count - 1) on ParallelThreads(count, num_threads) threads, the calling
/// thread among them; returns when all are done. Jobs are handed out in index order, so a
/// job's result must not depend on which thread runs it.
///
/// When jobs throw, no further job is started, the running ones finish, and the exception
/// of the lowest-numbered failed job is rethrown on the calling thread. Every job below
/// that index has run, so which exception comes out does not depend on timing.
template <typename Job>
void RunParallel(std::size_t count, int num_threads, Job job) {
  const int threads = ParallelThreads(count, num_threads);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::exception_ptr error;
  std::size_t error_index = std::numeric_limits<std::size_t>::max();
  auto worker = [&]() noexcept {
    // Every index taken is run, so the jobs run are a prefix of 0 .. count - 1.
    while (!failed.load(std::memory_order_relaxed)) {
      const std::size_t i = next++;
      if (i >= count) break;
      try {
        job(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (i < error_index) {
          error_index = i;
          error = std::current_exception();
        }
        failed.store(true, std::memory_order_relaxed);
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& thread : pool) thread.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace onral
