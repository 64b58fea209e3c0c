// Precision / recall of loop detections against a GroundTruth.
#pragma once

#include <utility>
#include <vector>

#include "loopdetect/ground_truth.h"

namespace loopdetect {

// False positives by the ground-truth distance |p_i - p_j| between the two frames' positions: a
// detection a lane away from the old path is a different failure from one on a wrong street. Bands
// are (lower, upper] like the ground truth's own rule (a true loop is within radius_m, inclusive):
// the first starts just beyond the radius, so it is empty when the radius is 6 m or more.
struct FalseLoopBands {
  int radius_to_6m = 0;    // radius_m < d <= 6 m: the right street, a lane or two beside the old path
  int from_6_to_10m = 0;   // 6 < d <= 10 m
  int from_10_to_25m = 0;  // 10 < d <= 25 m
  int beyond_25m = 0;      // d > 25 m: a wrong place
  int unknown = 0;         // no distance: a pair-list ground truth holds no positions
};

struct DetectionMetrics {
  int tp = 0;  // detections on a true loop
  int fp = 0;  // detections on an eligible pair that is not a true loop
  int fn = 0;  // frames with a true loop and no true-positive detection
  // tp / (tp + fp); defined as 1 when there is no counted detection (tp + fp = 0).
  double precision = 1.0;
  // Frames with a true-positive detection / gt_loop_frames, which is tp / gt_loop_frames when
  // each query frame has at most one detection (an online detector's output); defined as 1 when
  // gt_loop_frames = 0 (nothing to find, nothing missed).
  double recall = 1.0;
  // 2 precision recall / (precision + recall); 0 when both are 0.
  double f1 = 1.0;
  int frames = 0;          // frames evaluated: 0 .. frames-1
  int gt_loop_frames = 0;  // frames among them with a true loop
  int ignored = 0;         // detections on pairs that are not eligible (not counted)
  FalseLoopBands fp_bands;  // the FP detections by distance; its five counts sum to fp
};

// Scores detections (query, match) on frames 0 .. num_frames-1 (a run may stop before the end of
// the ground truth): a detection on a pair that is not eligible is ignored, one on a true loop
// is a TP, any other is an FP, counted in its band of GroundTruth::Distance. InvalidArgumentError
// when num_frames is outside 0 .. gt.num_frames() or a detection names a frame outside
// 0 .. num_frames-1.
DetectionMetrics Evaluate(const std::vector<std::pair<int, int>>& detections, int num_frames, const GroundTruth& gt);

}  // namespace loopdetect
