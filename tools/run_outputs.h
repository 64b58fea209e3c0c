// The files a run writes (loops.csv, frame_times.csv, metrics.json, timing.json, config.yaml) and its summary.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "loopdetect/pose_error.h"

namespace loopdetect::cli {

struct StageSummary {
  std::string name;
  double median_ms = 0.0;
  double p95_ms = 0.0;
  double mean_ms = 0.0;
};

// The pose columns of a loops.csv row (all 0 without a pose), as loops.csv and the Python
// module's results give them.
struct PoseColumns {
  Eigen::Vector3d match_center = Eigen::Vector3d::Zero();  // direction of the match camera's centre in the query camera's frame (unit)
  double rotation_deg = 0.0;                                // angle of R, degrees
  Eigen::Vector4d quaternion = Eigen::Vector4d::Zero();     // R as w, x, y, z with w >= 0
};
PoseColumns LoopPoseColumns(const GeometricVerificationResult& verification);

struct RunOutputs {
  std::optional<DetectionMetrics> metrics;  // when ground truth exists
  std::optional<LoopPoseEvaluation> pose_errors;  // with the metrics
  std::string ground_truth_source;          // "poses (radius 4 m, ...)" or the pairs file
  std::vector<StageSummary> stages;
};

// Appends the result of the frame just processed and, with detector.confirm_window, settles the
// previous frame's pending loop as the detector did (confirmed or unconfirmed).
void RecordResult(const LoopDetector& detector, DetectionResult result, std::vector<DetectionResult>* results);

// The frame's odometry pose for LoopDetector::Process (nothing when the dataset has none).
inline std::optional<OdometryPose> FrameOdometry(const Frame& frame) {
  if (!frame.has_odometry) return std::nullopt;
  return OdometryPose{frame.odometry_orientation, frame.odometry_position};
}

// Ground truth for the dataset as the config asks: the external pair list when given, else from
// the poses when the dataset has positions, else none.
std::optional<GroundTruth> BuildGroundTruth(const RunConfig& config, const Dataset& dataset, std::string* source);

// (query, match) frame positions of the loops, for Evaluate().
std::vector<std::pair<int, int>> DetectedPairs(const std::vector<DetectionResult>& results);

// Every loop with its relative pose (if any), for EvaluateLoopPoses().
std::vector<LoopRelativePose> LoopPoses(const std::vector<DetectionResult>& results);

// "radius-6 m", "6-10 m", "10-25 m", "> 25 m", "unknown" with their counts, for summaries.
std::vector<std::pair<std::string, int>> FalseLoopBandCounts(const FalseLoopBands& bands, double radius_m);

std::vector<StageSummary> SummariseStages(const std::vector<DetectionResult>& results);

// loops.csv (one row per frame: decision, scores, match; no timing, so that the file is the same
// for the same input, configuration and seeds) and frame_times.csv (per-frame stage times, ms),
// atomically. A run with --checkpoint-every writes them with every checkpoint.
void WritePerFrameOutputs(const std::string& out_dir, const Dataset& dataset, const std::vector<DetectionResult>& results);

// Writes every output file atomically into `out_dir`.
RunOutputs WriteRunOutputs(const std::string& out_dir, const RunConfig& config, const Dataset& dataset,
                           const std::vector<DetectionResult>& results);

void PrintRunSummary(std::ostream& out, const RunConfig& config, const Dataset& dataset,
                     const std::vector<DetectionResult>& results, const RunOutputs& outputs, double wall_s);

}  // namespace loopdetect::cli
