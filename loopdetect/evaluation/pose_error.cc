#include "loopdetect/pose_error.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "loopdetect/errors.h"
#include "loopdetect/evaluation/quantile.h"

namespace loopdetect {
namespace {

constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;
// The 95 % quantile of chi-square with 6 degrees of freedom.
constexpr double kChiSquare6At95 = 12.5916;
// Camera centres closer than this give the true translation no direction.
constexpr double kMinBaselineM = 1e-6;

// Angle between two non-zero vectors, degrees; atan2 keeps small and near-180 angles accurate
// (acos of the cosine loses half the digits there).
double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kDegreesPerRadian;
}

// Angle of the rotation closest to `m` (a rotation up to rounding), degrees in [0, 180].
double RotationAngleDeg(const Eigen::Matrix3d& m) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(m).normalized();
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())) * kDegreesPerRadian;
}

// Axis times angle (radians) of the rotation closest to `m`.
Eigen::Vector3d RotationVector(const Eigen::Matrix3d& m) {
  const Eigen::AngleAxisd a(Eigen::Quaterniond(m).normalized());
  return a.axis() * a.angle();
}

// Median and p90 of `values` (count, median, p90), zeros when empty.
std::tuple<int, double, double> Summarise(std::vector<double> values) {
  if (values.empty()) return {0, 0.0, 0.0};
  std::sort(values.begin(), values.end());
  return {static_cast<int>(values.size()), internal::Quantile(values, 0.5), internal::Quantile(values, 0.9)};
}

AngleErrorStats SummariseAngles(std::vector<double> angles) {
  AngleErrorStats s;
  std::tie(s.count, s.median_deg, s.p90_deg) = Summarise(std::move(angles));
  return s;
}

DistanceErrorStats SummariseDistances(std::vector<double> distances) {
  DistanceErrorStats s;
  std::tie(s.count, s.median_m, s.p90_m) = Summarise(std::move(distances));
  return s;
}

struct Accumulator {
  int loops = 0;
  int loops_with_pose = 0;
  std::vector<double> rotation_deg;
  std::vector<double> translation_deg;
  int loops_with_metric_pose = 0;
  std::vector<double> metric_rotation_deg;
  std::vector<double> metric_translation_m;
  std::vector<double> normalised_errors;

  void Add(const LoopRelativePose& loop, const std::optional<RelativePoseError>& error,
           const std::optional<MetricPoseError>& metric) {
    ++loops;
    loops_with_pose += loop.has_pose;
    loops_with_metric_pose += loop.has_metric_pose;
    if (metric) {
      metric_rotation_deg.push_back(metric->rotation_deg);
      metric_translation_m.push_back(metric->translation_m);
      if (metric->normalised_error) normalised_errors.push_back(*metric->normalised_error);
    }
    if (!error) return;
    rotation_deg.push_back(error->rotation_deg);
    if (error->translation_direction_deg) translation_deg.push_back(*error->translation_direction_deg);
  }

  PoseErrorSummary Summary() const {
    PoseErrorSummary s;
    s.loops = loops;
    s.loops_with_pose = loops_with_pose;
    s.rotation_deg = SummariseAngles(rotation_deg);
    s.translation_direction_deg = SummariseAngles(translation_deg);
    s.loops_with_metric_pose = loops_with_metric_pose;
    s.metric_rotation_deg = SummariseAngles(metric_rotation_deg);
    s.metric_translation_m = SummariseDistances(metric_translation_m);
    double ignored = 0.0;
    std::tie(s.metric_covariance.count, s.metric_covariance.median, ignored) = Summarise(normalised_errors);
    if (!normalised_errors.empty()) {
      const auto within = std::count_if(normalised_errors.begin(), normalised_errors.end(), [](double e) { return e <= kChiSquare6At95; });
      s.metric_covariance.within_95 = static_cast<double>(within) / static_cast<double>(normalised_errors.size());
    }
    return s;
  }
};

// The true pose of the query camera in the match camera's frame, X_match = rotation X_query +
// translation (metres); nothing when a frame lacks its ground-truth position or orientation.
struct TruePose {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
};
std::optional<TruePose> TrueRelativePose(const Frame& query, const Frame& match) {
  if (!query.has_position || !query.has_orientation || !match.has_position || !match.has_orientation) return std::nullopt;
  const Eigen::Matrix3d r_wm = match.orientation.normalized().toRotationMatrix();
  return TruePose{r_wm.transpose() * query.orientation.normalized().toRotationMatrix(),
                  r_wm.transpose() * (query.position - match.position)};
}

}  // namespace

std::optional<RelativePoseError> LoopPoseError(const LoopRelativePose& loop, const Frame& query, const Frame& match) {
  if (!loop.has_pose) return std::nullopt;
  const std::string name = "loop " + std::to_string(loop.query) + " -> " + std::to_string(loop.match);
  if (!loop.rotation.allFinite() || !loop.translation.allFinite())
    throw InvalidArgumentError(name + ": the relative pose is not finite");
  if (loop.translation.norm() == 0.0) throw InvalidArgumentError(name + ": the translation is zero (no direction)");
  const std::optional<TruePose> truth = TrueRelativePose(query, match);
  if (!truth) return std::nullopt;
  RelativePoseError e;
  e.rotation_deg = RotationAngleDeg(loop.rotation * truth->rotation.transpose());
  if (truth->translation.norm() >= kMinBaselineM) e.translation_direction_deg = AngleDeg(loop.translation, truth->translation);
  return e;
}

std::optional<MetricPoseError> LoopMetricPoseError(const LoopRelativePose& loop, const Frame& query, const Frame& match) {
  if (!loop.has_metric_pose) return std::nullopt;
  if (!loop.metric_rotation.allFinite() || !loop.metric_translation.allFinite())
    throw InvalidArgumentError("loop " + std::to_string(loop.query) + " -> " + std::to_string(loop.match) + ": the metric pose is not finite");
  const std::optional<TruePose> truth = TrueRelativePose(query, match);
  if (!truth) return std::nullopt;
  MetricPoseError e;
  e.rotation_deg = RotationAngleDeg(loop.metric_rotation * truth->rotation.transpose());
  e.translation_m = (loop.metric_translation - truth->translation).norm();
  if (loop.metric_covariance.allFinite() && !loop.metric_covariance.isZero(0.0)) {
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(loop.metric_covariance);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive() && (ldlt.vectorD().array() > 0.0).all()) {
      Eigen::Matrix<double, 6, 1> error;
      error.head<3>() = RotationVector(loop.metric_rotation.transpose() * truth->rotation);
      error.tail<3>() = truth->translation - loop.metric_translation;
      e.normalised_error = error.dot(ldlt.solve(error));
    }
  }
  return e;
}

LoopPoseEvaluation EvaluateLoopPoses(const std::vector<LoopRelativePose>& loops, const std::vector<Frame>& frames,
                                     const GroundTruth& gt) {
  const int n = std::min(static_cast<int>(frames.size()), gt.num_frames());
  Accumulator true_loops, all_loops;
  for (const LoopRelativePose& loop : loops) {
    for (int f : {loop.query, loop.match}) {
      if (f < 0 || f >= n) {
        throw InvalidArgumentError("evaluate poses: loop " + std::to_string(loop.query) + " -> " + std::to_string(loop.match) +
                                   " names frame " + std::to_string(f) + ", outside 0.." + std::to_string(n - 1));
      }
    }
    const Frame& query = frames[static_cast<std::size_t>(loop.query)];
    const Frame& match = frames[static_cast<std::size_t>(loop.match)];
    const auto error = LoopPoseError(loop, query, match);
    const auto metric = LoopMetricPoseError(loop, query, match);
    all_loops.Add(loop, error, metric);
    if (gt.IsTrueLoop(loop.query, loop.match)) true_loops.Add(loop, error, metric);
  }
  return {true_loops.Summary(), all_loops.Summary()};
}

}  // namespace loopdetect
