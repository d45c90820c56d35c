#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace onral {

/// Progress of long work on stderr, for tools only: a redrawn bar on a terminal; on a file
/// or pipe, one plain line every `plain_every` percent so logs stay readable. `label` starts
/// every line (the tool's name); `unit` names what is counted ("trials").
class Progress {
 public:
  Progress(std::string label, std::size_t total, bool terminal, int plain_every = 10,
           std::string unit = "");
  ~Progress();
  void Advance(std::size_t steps = 1);
  void Finish();

 private:
  void Draw();
  std::string label_;
  std::string unit_;  // with a leading space, or empty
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
