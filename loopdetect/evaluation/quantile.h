// Quantiles of sorted samples, shared by the evaluation summaries.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace loopdetect::internal {

// Value at quantile q in [0, 1] of sorted, non-empty `v`, linear between the neighbouring order
// statistics at rank q (size - 1) (numpy's default).
inline double Quantile(const std::vector<double>& v, double q) {
  const double rank = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  const double frac = rank - static_cast<double>(lo);
  return v[lo] + (v[hi] - v[lo]) * frac;
}

}  // namespace loopdetect::internal
