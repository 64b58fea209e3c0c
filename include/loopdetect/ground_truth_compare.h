// How a published loop-closure pair list agrees with the pose-derived ground truth
// (ground_truth.h): which published pairs are true loops under our rule, which are too far
// apart, which the rule would not even consider (too close in time or in travelled path), how
// far apart the published pairs are, and at which radius the two agree best.
//
// Frames and pairs are numbered by position in the frame list (0 .. frames.size()-1); pass the
// dataset's full sequence (trajectory_frames.h), as published matrices count every frame.
// A pair's "query" is its later frame; a "loop frame" of the pose-derived ground truth is a
// frame with a true loop to some earlier frame (GroundTruth::HasTrueLoop).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"

namespace loopdetect {

struct GroundTruthCompareOptions {
  // The rule the published pairs are judged by (radius, minimum time gap, minimum travel).
  GroundTruthOptions ground_truth;
  // Distance histogram of the published pairs: bins [k w, (k+1) w) for k = 0 .. ceil(max/w)-1,
  // w = histogram_bin_m; pairs at histogram_max_m or farther are counted in `beyond`. Metres.
  double histogram_bin_m = 1.0;
  double histogram_max_m = 20.0;
  // Radii at which the agreement is also measured (RadiusAgreement); each > 0 metres. Empty =
  // no sweep.
  std::vector<double> sweep_radii_m;

  void Check() const;  // InvalidArgumentError listing every bad field
};

// Distances between the two frames of pairs, metres.
struct DistanceSummary {
  std::int64_t count = 0;  // pairs whose two frames both have a position
  // Order statistics; all 0 when count is 0. Percentiles interpolate linearly between the two
  // nearest sorted values at rank q (count - 1) (numpy's default): median = q 0.5.
  double min_m = 0.0;
  double median_m = 0.0;
  double p90_m = 0.0;
  double p95_m = 0.0;
  double max_m = 0.0;
  double bin_m = 1.0;                    // width of the histogram's bins
  std::vector<std::int64_t> histogram;   // histogram[k]: k bin_m <= distance < (k+1) bin_m
  std::int64_t beyond = 0;               // distance >= histogram.size() * bin_m
};

// Agreement of the published list with the pose-derived ground truth at one radius (the time
// and travel conditions of GroundTruthCompareOptions::ground_truth unchanged).
struct RadiusAgreement {
  double radius_m = 0.0;
  std::int64_t pose_pairs = 0;    // pose-derived true-loop pairs
  int pose_loop_frames = 0;       // pose-derived loop frames
  std::int64_t common_pairs = 0;  // published pairs that are pose-derived true loops
  int common_frames = 0;          // pose-derived loop frames that are published query frames
  // 2 common / (pose + published), pairs and frames; 0 when both sets are empty.
  double pair_f1 = 0.0;
  double frame_f1 = 0.0;
};

struct GroundTruthComparison {
  GroundTruthOptions rule;  // the options the counts below were made with
  int frames = 0;
  int positioned_frames = 0;

  // --- pose-derived ground truth ----------------------------------------------------------
  std::int64_t pose_pairs = 0;  // true-loop pairs (i, j), j < i
  int pose_loop_frames = 0;

  // --- published list ---------------------------------------------------------------------
  std::int64_t published_pairs = 0;  // distinct pairs, (i, i) never counted
  int published_query_frames = 0;    // distinct later frames of the pairs
  int published_frames = 0;          // distinct frames in either role

  // Each published pair in exactly one class; the five counts add up to published_pairs.
  std::int64_t published_true_loops = 0;    // eligible and within the radius
  std::int64_t published_eligible_far = 0;  // eligible, farther than the radius
  // Not eligible, by the first condition that fails, in this order:
  std::int64_t published_without_position = 0;    // a frame has no position
  std::int64_t published_too_close_in_time = 0;   // t_i - t_j < min_gap_s
  std::int64_t published_too_little_travel = 0;   // time gap enough, path j -> i < min_travel_m
  std::int64_t published_not_eligible() const {
    return published_without_position + published_too_close_in_time + published_too_little_travel;
  }
  // Smallest time gap and travelled path between the two frames of a published pair (pairs
  // with both positions); 0 when there is none.
  double published_min_gap_s = 0.0;
  double published_min_travel_m = 0.0;

  // --- frame level ------------------------------------------------------------------------
  // Frames that are both a pose-derived loop frame and a published query frame, and each side's
  // remainder.
  int common_frames = 0;
  int pose_loop_frames_not_published = 0;
  int published_query_frames_not_pose_loops = 0;

  DistanceSummary published_distances;  // over the published pairs

  // One entry per GroundTruthCompareOptions::sweep_radii_m, in that order.
  std::vector<RadiusAgreement> sweep;
  // Index into `sweep` of the highest pair_f1 / frame_f1 (the smaller radius on ties); -1 when
  // the sweep is empty.
  int best_pair_f1 = -1;
  int best_frame_f1 = -1;
};

// Compares `published_pairs` (either order within a pair; duplicates and (i, i) dropped) with
// the ground truth of `frames` under `options`. InvalidArgumentError when a pair names a frame
// outside 0 .. frames.size()-1, for bad options, or when GroundTruth::FromPositions refuses the
// frames (non-finite or decreasing times).
GroundTruthComparison CompareGroundTruth(const std::vector<Frame>& frames,
                                         const std::vector<std::pair<int, int>>& published_pairs,
                                         const GroundTruthCompareOptions& options);

// Distances summarised as DistanceSummary describes. InvalidArgumentError when bin_m is not > 0,
// max_m < bin_m, or a distance is negative or not finite.
DistanceSummary SummarizeDistances(std::vector<double> distances_m, double bin_m, double max_m);

}  // namespace loopdetect
