// Single-Add times of a growing database, for the benches: the worst one (and the frame it added)
// and the 99th percentile, since the database re-lays its index out now and then inside an Add
// and a median would hide that.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace loopdetect::cli {

class AddTimes {
 public:
  void Record(std::size_t frame, double ms) {
    ms_.push_back(ms);
    if (ms > max_ms_ || ms_.size() == 1) {
      max_ms_ = ms;
      max_frame_ = frame;
    }
  }
  void Clear() { *this = AddTimes(); }
  std::size_t count() const { return ms_.size(); }
  double max_ms() const { return max_ms_; }
  std::size_t max_frame() const { return max_frame_; }
  // The element of rank ceil(0.99 n) - 1 (no interpolation), 0 for none.
  double p99_ms() const {
    if (ms_.empty()) return 0.0;
    std::vector<double> sorted = ms_;
    const std::size_t rank = (sorted.size() * 99 + 99) / 100 - 1;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(rank), sorted.end());
    return sorted[rank];
  }

 private:
  std::vector<double> ms_;
  double max_ms_ = 0.0;
  std::size_t max_frame_ = 0;
};

}  // namespace loopdetect::cli
