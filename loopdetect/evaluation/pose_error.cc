#include "loopdetect/pose_error.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "loopdetect/errors.h"
#include "loopdetect/evaluation/quantile.h"

namespace loopdetect {
namespace {

constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;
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

AngleErrorStats Summarise(std::vector<double> angles) {
  AngleErrorStats s;
  s.count = static_cast<int>(angles.size());
  if (angles.empty()) return s;
  std::sort(angles.begin(), angles.end());
  s.median_deg = internal::Quantile(angles, 0.5);
  s.p90_deg = internal::Quantile(angles, 0.9);
  return s;
}

struct Accumulator {
  int loops = 0;
  int loops_with_pose = 0;
  std::vector<double> rotation_deg;
  std::vector<double> translation_deg;

  void Add(const LoopRelativePose& loop, const std::optional<RelativePoseError>& error) {
    ++loops;
    loops_with_pose += loop.has_pose;
    if (!error) return;
    rotation_deg.push_back(error->rotation_deg);
    if (error->translation_direction_deg) translation_deg.push_back(*error->translation_direction_deg);
  }

  PoseErrorSummary Summary() const {
    PoseErrorSummary s;
    s.loops = loops;
    s.loops_with_pose = loops_with_pose;
    s.rotation_deg = Summarise(rotation_deg);
    s.translation_direction_deg = Summarise(translation_deg);
    return s;
  }
};

}  // namespace

std::optional<RelativePoseError> LoopPoseError(const LoopRelativePose& loop, const Frame& query, const Frame& match) {
  if (!loop.has_pose) return std::nullopt;
  const std::string name = "loop " + std::to_string(loop.query) + " -> " + std::to_string(loop.match);
  if (!loop.rotation.allFinite() || !loop.translation.allFinite())
    throw InvalidArgumentError(name + ": the relative pose is not finite");
  if (loop.translation.norm() == 0.0) throw InvalidArgumentError(name + ": the translation is zero (no direction)");
  if (!query.has_position || !query.has_orientation || !match.has_position || !match.has_orientation) return std::nullopt;
  const Eigen::Matrix3d r_wq = query.orientation.normalized().toRotationMatrix();
  const Eigen::Matrix3d r_wm = match.orientation.normalized().toRotationMatrix();
  const Eigen::Matrix3d r_gt = r_wm.transpose() * r_wq;
  RelativePoseError e;
  e.rotation_deg = RotationAngleDeg(loop.rotation * r_gt.transpose());
  const Eigen::Vector3d baseline = query.position - match.position;
  if (baseline.norm() >= kMinBaselineM) e.translation_direction_deg = AngleDeg(loop.translation, r_wm.transpose() * baseline);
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
    const auto error = LoopPoseError(loop, frames[static_cast<std::size_t>(loop.query)], frames[static_cast<std::size_t>(loop.match)]);
    all_loops.Add(loop, error);
    if (gt.IsTrueLoop(loop.query, loop.match)) true_loops.Add(loop, error);
  }
  return {true_loops.Summary(), all_loops.Summary()};
}

}  // namespace loopdetect
