// Error of the relative pose a loop reports (GeometricVerificationResult: X_match = R X_query +
// s t, |t| = 1, monocular scale s unknown) against the ground-truth poses of its two frames: what
// a SLAM back end consumes of a loop.
//
// With R_wq, R_wm the frames' camera-to-world rotations (Frame::orientation) and c_q, c_m their
// camera centres (Frame::position), the true relative pose is
//   R_gt = R_wm^T R_wq,   t_gt = R_wm^T (c_q - c_m) (up to scale),
// the rotation error is the angle of R R_gt^T and the translation direction error the angle
// between t and t_gt, both in degrees in [0, 180].
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"

namespace loopdetect {

// One reported loop and its relative pose (DetectionResult::query, match, verification).
struct LoopRelativePose {
  int query = 0;  // frame numbers: positions in the frame list (0 .. frames.size()-1)
  int match = 0;
  bool has_pose = false;  // the loop came with a pose; rotation / translation unused otherwise
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // query camera -> match camera
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // direction (any length > 0)
  // The metric pose of a loop localised with odometry (DetectionResult::has_metric_pose), the
  // translation in metres.
  bool has_metric_pose = false;
  Eigen::Matrix3d metric_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d metric_translation = Eigen::Vector3d::Zero();
  // DetectionResult::metric_covariance (rotation on the right, radians; translation, metres);
  // zero when unknown.
  Eigen::Matrix<double, 6, 6> metric_covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

struct RelativePoseError {
  double rotation_deg = 0.0;
  // Undefined (nullopt) when the two camera centres are less than 1e-6 m apart: the true
  // translation has no direction.
  std::optional<double> translation_direction_deg;
};

// Error of a loop's metric pose: the angle of R_metric R_gt^T (degrees) and |t_metric - t_gt|
// with t_gt at its true length (metres).
struct MetricPoseError {
  double rotation_deg = 0.0;
  double translation_m = 0.0;
  // The error's squared Mahalanobis distance under metric_covariance (e^T C^-1 e with e = (d, t_gt
  // - t_metric), R_gt = R_metric Exp(d)): chi-square with 6 degrees of freedom when the covariance
  // is right. Nullopt when the covariance is zero or not positive definite.
  std::optional<double> normalised_error;
};

// The error of one loop's pose; nullopt when !loop.has_pose or a frame lacks its ground-truth
// position or orientation. InvalidArgumentError when the rotation or translation is not finite or
// the translation is zero.
std::optional<RelativePoseError> LoopPoseError(const LoopRelativePose& loop, const Frame& query, const Frame& match);
// The error of its metric pose: nullopt when !loop.has_metric_pose or a frame lacks its
// ground-truth pose; InvalidArgumentError when the metric pose is not finite.
std::optional<MetricPoseError> LoopMetricPoseError(const LoopRelativePose& loop, const Frame& query, const Frame& match);

// Median and 90th percentile of a set of angles, linear between the nearest sorted values at rank
// q (count - 1) (numpy's default): the median of an even count is the mean of the middle two.
struct AngleErrorStats {
  int count = 0;            // angles summarised; median and p90 are 0 when there is none
  double median_deg = 0.0;
  double p90_deg = 0.0;
};

// The same for distances (metres).
struct DistanceErrorStats {
  int count = 0;
  double median_m = 0.0;
  double p90_m = 0.0;
};

// Whether the metric poses' covariances are right: over the loops with a normalised error, its
// median (5.35 for chi-square with 6 degrees of freedom) and the fraction of loops within the
// covariance's 95 % region (normalised error <= 12.59). Overconfident covariances give more,
// and fewer within.
struct CovarianceConsistency {
  int count = 0;
  double median = 0.0;
  double within_95 = 0.0;
};

struct PoseErrorSummary {
  int loops = 0;            // loops in the set
  int loops_with_pose = 0;  // of them, with a pose (has_pose)
  // Over the loops with a pose whose two frames have a ground-truth position and orientation.
  AngleErrorStats rotation_deg;
  // Over those whose true translation has a direction (see RelativePoseError).
  AngleErrorStats translation_direction_deg;
  int loops_with_metric_pose = 0;  // of the loops, with a metric pose (has_metric_pose)
  // Over those whose frames have a ground-truth position and orientation.
  AngleErrorStats metric_rotation_deg;
  DistanceErrorStats metric_translation_m;
  CovarianceConsistency metric_covariance;
};

struct LoopPoseEvaluation {
  PoseErrorSummary true_loops;  // the loops on a true loop of the ground truth (the TPs)
  PoseErrorSummary all_loops;   // every loop given, TP, FP or ignored
};

// Summarises LoopPoseError over `loops` (query / match index `frames`) and, separately, over
// those with gt.IsTrueLoop(query, match). InvalidArgumentError when a loop names a frame outside
// 0 .. frames.size()-1 or gt.num_frames()-1, and as LoopPoseError.
LoopPoseEvaluation EvaluateLoopPoses(const std::vector<LoopRelativePose>& loops, const std::vector<Frame>& frames,
                                     const GroundTruth& gt);

}  // namespace loopdetect
