// Elapsed times and their medians, for the per-frame timings of the detector and the tools.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <vector>

namespace loopdetect::internal {

using SteadyClock = std::chrono::steady_clock;

inline double MillisecondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

inline double SecondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// The element of rank size/2 (of an even count, the upper of the two middle ones; no averaging),
// 0 for none.
inline double UpperMedian(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace loopdetect::internal
