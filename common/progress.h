#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace onral {

/// Progress of long work on stderr, for tools only: a redrawn bar on a terminal; on a file
/// or pipe, one plain line every `plain_every` percent so logs stay readable.
class Progress {
 public:
  Progress(std::string label, std::size_t total, bool terminal, int plain_every = 25);
  ~Progress();
  void Advance(std::size_t steps = 1);
  void Finish();

 private:
  void Draw();
  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool terminal_;
  int plain_every_;
  int last_plain_percent_ = -1;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace onral
