// A progress bar on stderr for long-running commands: redrawn at most ten times a second,
// with a rate and an estimate of the time left. Safe to call from several threads.
#pragma once

#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace loopdetect::cli {

class ProgressBar {
 public:
  ProgressBar(std::string label, std::size_t total);
  ~ProgressBar();
  void Update(std::size_t done);
  void Increment() { Update(done_ + 1); }
  void SetTotal(std::size_t total);
  void Finish();  // draws 100 % and ends the line

 private:
  void Draw(bool force);
  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool finished_ = false;
  bool enabled_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
};

}  // namespace loopdetect::cli
