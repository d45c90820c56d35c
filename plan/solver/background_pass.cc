#include "plan/solver/background_pass.h"

#include <utility>

namespace onral::plan::solver_internal {

BackgroundPass::~BackgroundPass() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void BackgroundPass::Start(Work work, bool threaded) {
  work_ = std::move(work);
  if (threaded) thread_ = std::thread([this] { RunWork(); });
}

void BackgroundPass::Finish() {
  if (thread_.joinable()) {
    thread_.join();
  } else if (work_) {
    RunWork();
  }
  work_ = nullptr;
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

void BackgroundPass::RunWork() {
  try {
    work_(stop_);
  } catch (...) {
    error_ = std::current_exception();
  }
  done_ = true;
}

}  // namespace onral::plan::solver_internal
