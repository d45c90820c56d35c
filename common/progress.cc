#include "common/progress.h"

#include <cstdio>

namespace onral {

Progress::Progress(std::string label, std::size_t total, bool terminal, int plain_every,
                   std::string unit)
    : label_(std::move(label)),
      unit_(unit.empty() ? unit : " " + unit),
      total_(total),
      terminal_(terminal),
      plain_every_(plain_every > 0 ? plain_every : 25),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { Finish(); }

void Progress::Advance(std::size_t steps) {
  done_ += steps;
  if (done_ > total_) done_ = total_;
  Draw();
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  done_ = total_;
  if (terminal_) {
    Draw();
    std::fputc('\n', stderr);
  } else {
    double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::fprintf(stderr, "%s: %zu/%zu%s done in %.1f s\n", label_.c_str(), done_, total_,
                 unit_.c_str(), seconds);
  }
}

void Progress::Draw() {
  const int percent = total_ == 0 ? 100 : static_cast<int>(100.0 * done_ / total_);
  auto now = std::chrono::steady_clock::now();
  if (terminal_) {
    if (done_ != total_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    const int width = 30;
    const int filled = width * percent / 100;
    std::string bar(filled, '#');
    bar.resize(width, '.');
    double seconds = std::chrono::duration<double>(now - start_).count();
    std::fprintf(stderr, "\r%s [%s] %3d%% %zu/%zu%s %.1fs", label_.c_str(), bar.c_str(), percent,
                 done_, total_, unit_.c_str(), seconds);
    std::fflush(stderr);
  } else if (done_ != total_ && percent / plain_every_ > last_plain_percent_ / plain_every_ &&
             percent > 0) {
    last_plain_percent_ = percent;
    std::fprintf(stderr, "%s: %zu/%zu%s (%d%%)\n", label_.c_str(), done_, total_, unit_.c_str(),
                 percent);
  }
}

}  // namespace onral
