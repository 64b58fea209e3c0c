#include "loopdetect/ground_truth_compare.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/evaluation/quantile.h"

namespace loopdetect {
namespace {

using internal::FormatNumber;
using internal::Quantile;

double F1(std::int64_t common, std::int64_t a, std::int64_t b) {
  return a + b == 0 ? 0.0 : 2.0 * static_cast<double>(common) / static_cast<double>(a + b);
}

std::int64_t CountTruePairs(const GroundTruth& gt) {
  std::int64_t pairs = 0;
  for (int i = 0; i < gt.num_frames(); ++i) pairs += static_cast<std::int64_t>(gt.TrueLoopsOf(i).size());
  return pairs;
}

// Pose-derived ground truth at `radius_m` against the published pairs.
RadiusAgreement Agree(const std::vector<Frame>& frames, const std::vector<std::pair<int, int>>& pairs,
                      const std::vector<char>& published_query, int published_query_frames, GroundTruthOptions rule,
                      double radius_m, GroundTruth* out_gt = nullptr) {
  rule.radius_m = radius_m;
  GroundTruth gt = GroundTruth::FromPositions(frames, rule);
  RadiusAgreement a;
  a.radius_m = radius_m;
  a.pose_pairs = CountTruePairs(gt);
  a.pose_loop_frames = gt.num_loop_frames();
  for (const auto& [later, earlier] : pairs) a.common_pairs += gt.IsTrueLoop(later, earlier);
  for (int i = 0; i < gt.num_frames(); ++i) a.common_frames += gt.HasTrueLoop(i) && published_query[static_cast<std::size_t>(i)];
  a.pair_f1 = F1(a.common_pairs, a.pose_pairs, static_cast<std::int64_t>(pairs.size()));
  a.frame_f1 = F1(a.common_frames, a.pose_loop_frames, published_query_frames);
  if (out_gt) *out_gt = std::move(gt);
  return a;
}

int BestIndex(const std::vector<RadiusAgreement>& sweep, double RadiusAgreement::*field) {
  int best = -1;
  for (std::size_t k = 0; k < sweep.size(); ++k) {
    const RadiusAgreement& a = sweep[k];
    if (best < 0) {
      best = static_cast<int>(k);
      continue;
    }
    const RadiusAgreement& b = sweep[static_cast<std::size_t>(best)];
    if (a.*field > b.*field || (a.*field == b.*field && a.radius_m < b.radius_m)) best = static_cast<int>(k);
  }
  return best;
}

}  // namespace

void GroundTruthCompareOptions::Check() const {
  std::string errors;
  try {
    ground_truth.Check();
  } catch (const InvalidArgumentError& e) {
    errors += std::string(" ") + e.what() + ";";
  }
  if (!(histogram_bin_m > 0.0) || !std::isfinite(histogram_bin_m)) {
    errors += " histogram_bin_m must be > 0 m (got " + FormatNumber(histogram_bin_m) + ");";
  }
  if (!(histogram_max_m >= histogram_bin_m) || !std::isfinite(histogram_max_m)) {
    errors += " histogram_max_m must be >= histogram_bin_m (got " + FormatNumber(histogram_max_m) + ");";
  }
  for (std::size_t k = 0; k < sweep_radii_m.size(); ++k) {
    if (!(sweep_radii_m[k] > 0.0) || !std::isfinite(sweep_radii_m[k])) {
      errors += " sweep_radii_m[" + std::to_string(k) + "] must be > 0 m (got " + FormatNumber(sweep_radii_m[k]) + ");";
    }
  }
  if (!errors.empty()) throw InvalidArgumentError("invalid ground-truth comparison options:" + errors);
}

DistanceSummary SummarizeDistances(std::vector<double> distances_m, double bin_m, double max_m) {
  if (!(bin_m > 0.0) || !std::isfinite(bin_m) || !(max_m >= bin_m) || !std::isfinite(max_m)) {
    throw InvalidArgumentError("distance summary: bin " + FormatNumber(bin_m) + " m and maximum " + FormatNumber(max_m) +
                               " m must satisfy 0 < bin <= maximum");
  }
  DistanceSummary s;
  s.bin_m = bin_m;
  // A tiny tolerance so that 20 / 1 gives 20 bins, not 21 after rounding.
  s.histogram.assign(static_cast<std::size_t>(std::ceil(max_m / bin_m - 1e-9)), 0);
  for (double d : distances_m) {
    if (!(d >= 0.0) || !std::isfinite(d)) throw InvalidArgumentError("distance summary: distance " + FormatNumber(d) + " m");
    const double bin = std::floor(d / bin_m);
    if (bin >= static_cast<double>(s.histogram.size())) {
      ++s.beyond;
    } else {
      ++s.histogram[static_cast<std::size_t>(bin)];
    }
  }
  s.count = static_cast<std::int64_t>(distances_m.size());
  if (distances_m.empty()) return s;
  std::sort(distances_m.begin(), distances_m.end());
  s.min_m = distances_m.front();
  s.max_m = distances_m.back();
  s.median_m = Quantile(distances_m, 0.5);
  s.p90_m = Quantile(distances_m, 0.9);
  s.p95_m = Quantile(distances_m, 0.95);
  return s;
}

GroundTruthComparison CompareGroundTruth(const std::vector<Frame>& frames,
                                         const std::vector<std::pair<int, int>>& published_pairs,
                                         const GroundTruthCompareOptions& options) {
  options.Check();
  const int n = static_cast<int>(frames.size());
  std::vector<std::pair<int, int>> pairs;  // (later, earlier), sorted, distinct
  for (std::size_t k = 0; k < published_pairs.size(); ++k) {
    const auto [a, b] = published_pairs[k];
    for (int f : {a, b}) {
      if (f < 0 || f >= n) {
        throw InvalidArgumentError("ground-truth comparison: published pair " + std::to_string(k) + " (" + std::to_string(a) +
                                   ", " + std::to_string(b) + ") names frame " + std::to_string(f) + ", outside 0.." +
                                   std::to_string(n - 1));
      }
    }
    if (a != b) pairs.emplace_back(std::max(a, b), std::min(a, b));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());

  GroundTruthComparison c;
  c.rule = options.ground_truth;
  c.frames = n;
  c.published_pairs = static_cast<std::int64_t>(pairs.size());

  // Path length from frame 0, summed over consecutive positioned frames (as GroundTruth does).
  std::vector<double> travelled(frames.size(), 0.0);
  double path = 0.0;
  int last = -1;
  for (int i = 0; i < n; ++i) {
    const Frame& f = frames[static_cast<std::size_t>(i)];
    if (f.has_position) {
      ++c.positioned_frames;
      if (last >= 0) path += (f.position - frames[static_cast<std::size_t>(last)].position).norm();
      last = i;
    }
    travelled[static_cast<std::size_t>(i)] = path;
  }

  std::vector<char> published_query(frames.size(), 0), published_any(frames.size(), 0);
  for (const auto& [later, earlier] : pairs) {
    published_query[static_cast<std::size_t>(later)] = 1;
    published_any[static_cast<std::size_t>(later)] = 1;
    published_any[static_cast<std::size_t>(earlier)] = 1;
  }
  c.published_query_frames = static_cast<int>(std::count(published_query.begin(), published_query.end(), 1));
  c.published_frames = static_cast<int>(std::count(published_any.begin(), published_any.end(), 1));

  GroundTruth gt;
  const RadiusAgreement main = Agree(frames, pairs, published_query, c.published_query_frames, options.ground_truth,
                                     options.ground_truth.radius_m, &gt);
  c.pose_pairs = main.pose_pairs;
  c.pose_loop_frames = main.pose_loop_frames;
  c.common_frames = main.common_frames;
  c.pose_loop_frames_not_published = c.pose_loop_frames - c.common_frames;
  c.published_query_frames_not_pose_loops = c.published_query_frames - c.common_frames;

  std::vector<double> distances;
  double min_gap = std::numeric_limits<double>::infinity(), min_travel = std::numeric_limits<double>::infinity();
  for (const auto& [later, earlier] : pairs) {
    const Frame& fi = frames[static_cast<std::size_t>(later)];
    const Frame& fj = frames[static_cast<std::size_t>(earlier)];
    const double gap = fi.timestamp_s - fj.timestamp_s;
    const double travel = travelled[static_cast<std::size_t>(later)] - travelled[static_cast<std::size_t>(earlier)];
    if (fi.has_position && fj.has_position) {
      distances.push_back((fi.position - fj.position).norm());
      min_gap = std::min(min_gap, gap);
      min_travel = std::min(min_travel, travel);
    }
    if (gt.IsTrueLoop(later, earlier)) {
      ++c.published_true_loops;
    } else if (gt.IsEligible(later, earlier)) {
      ++c.published_eligible_far;
    } else if (!fi.has_position || !fj.has_position) {
      ++c.published_without_position;
    } else if (gap < options.ground_truth.min_gap_s) {
      ++c.published_too_close_in_time;
    } else {
      ++c.published_too_little_travel;
    }
  }
  if (!distances.empty()) {
    c.published_min_gap_s = min_gap;
    c.published_min_travel_m = min_travel;
  }
  c.published_distances = SummarizeDistances(std::move(distances), options.histogram_bin_m, options.histogram_max_m);

  for (double radius : options.sweep_radii_m) {
    c.sweep.push_back(Agree(frames, pairs, published_query, c.published_query_frames, options.ground_truth, radius));
  }
  c.best_pair_f1 = BestIndex(c.sweep, &RadiusAgreement::pair_f1);
  c.best_frame_f1 = BestIndex(c.sweep, &RadiusAgreement::frame_f1);
  return c;
}

}  // namespace loopdetect
