#include "tools/progress_bar.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace loopdetect::cli {

ProgressBar::ProgressBar(std::string label, std::size_t total)
    : label_(std::move(label)),
      total_(total),
      enabled_(std::getenv("LOOPDETECT_NO_PROGRESS") == nullptr),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_ - std::chrono::seconds(1)) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::SetTotal(std::size_t total) {
  std::lock_guard<std::mutex> lock(mutex_);
  total_ = total;
}

void ProgressBar::Update(std::size_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = done;
  Draw(false);
}

void ProgressBar::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  done_ = total_;
  Draw(true);
  if (enabled_ && isatty(STDERR_FILENO)) std::fputc('\n', stderr);
}

void ProgressBar::Draw(bool force) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  // Without a terminal (CI logs) redraw rarely so the log stays readable.
  const auto interval = isatty(STDERR_FILENO) ? std::chrono::milliseconds(100) : std::chrono::milliseconds(5000);
  if (!force && now - last_draw_ < interval) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double fraction = total_ ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  std::string bar(static_cast<std::size_t>(std::max(0, std::min(kWidth, filled))), '#');
  bar.resize(kWidth, '.');
  const double rate = elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0;
  const double eta = rate > 0 && total_ > done_ ? static_cast<double>(total_ - done_) / rate : 0.0;
  std::fprintf(stderr, "\r%s [%s] %3.0f%% %zu/%zu  %.1f/s  %.0fs elapsed, %.0fs left   ", label_.c_str(), bar.c_str(),
               fraction * 100.0, done_, total_, rate, elapsed, eta);
  if (!isatty(STDERR_FILENO)) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace loopdetect::cli
