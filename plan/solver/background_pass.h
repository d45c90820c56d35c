// Work that runs beside the trials (the grids of 4 bits, a policy graph pass): a thread of its
// own, a stop flag the work reads, and the exception it threw, rethrown where it is finished.
#pragma once

#include <atomic>
#include <exception>
#include <functional>
#include <thread>

namespace onral::plan::solver_internal {

class BackgroundPass {
 public:
  // The work; it should return soon once `stop` is set.
  using Work = std::function<void(const std::atomic<bool>& stop)>;

  BackgroundPass() = default;
  BackgroundPass(const BackgroundPass&) = delete;
  BackgroundPass& operator=(const BackgroundPass&) = delete;
  // Sets the stop flag and waits: the work never outlives what it reads (the solve ended
  // first, or an exception unwinds it).
  ~BackgroundPass();

  // Starts `work` on a thread of its own; with threaded = false, keeps it for Finish() to run
  // on the caller's thread (one thread: the same work, at the point where it is finished).
  void Start(Work work, bool threaded);
  // The work's thread has ended (never for work kept for Finish()).
  bool done() const { return done_; }
  // Waits for the work (or runs it here), then rethrows the exception it threw, if any.
  void Finish();
  // The flag the work reads, for parts that check it themselves.
  const std::atomic<bool>& stop() const { return stop_; }

 private:
  void RunWork();

  Work work_;
  std::thread thread_;
  std::atomic<bool> done_{false}, stop_{false};
  std::exception_ptr error_;
};

}  // namespace onral::plan::solver_internal
