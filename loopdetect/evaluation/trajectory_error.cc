#include "loopdetect/trajectory_error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Geometry>

#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

bool IsFinite(const Eigen::Isometry3d& pose) { return pose.matrix().allFinite(); }

void CheckTrajectories(std::size_t truth, std::size_t estimate, const char* what) {
  if (truth == 0) throw InvalidArgumentError(std::string(what) + ": empty trajectories");
  if (truth != estimate) {
    throw InvalidArgumentError(std::string(what) + ": the truth has " + std::to_string(truth) + " poses, the estimate " +
                               std::to_string(estimate));
  }
}

double AngleDeg(const Eigen::Matrix3d& rotation) {
  // From the quaternion: accurate near 0, unlike acos((trace - 1) / 2).
  return Eigen::AngleAxisd(Eigen::Quaterniond(rotation).normalized()).angle() * 180.0 / M_PI;
}

}  // namespace

const char* TrajectoryAlignmentName(TrajectoryAlignment alignment) {
  switch (alignment) {
    case TrajectoryAlignment::kNone: return "none";
    case TrajectoryAlignment::kSE3: return "se3";
    case TrajectoryAlignment::kSim3: return "sim3";
  }
  return "?";
}

TrajectoryAlignmentTransform AlignTrajectory(const std::vector<Eigen::Vector3d>& truth,
                                             const std::vector<Eigen::Vector3d>& estimate, TrajectoryAlignment alignment) {
  CheckTrajectories(truth.size(), estimate.size(), "AlignTrajectory");
  const auto n = static_cast<Eigen::Index>(truth.size());
  Eigen::Matrix3Xd p(3, n), q(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    p.col(k) = truth[static_cast<std::size_t>(k)];
    q.col(k) = estimate[static_cast<std::size_t>(k)];
  }
  if (!p.allFinite() || !q.allFinite()) throw InvalidArgumentError("AlignTrajectory: a position is not finite");
  TrajectoryAlignmentTransform transform;
  if (alignment == TrajectoryAlignment::kNone) return transform;
  if (n < 2) {  // one point: a translation is all there is
    transform.translation = p.col(0) - q.col(0);
    return transform;
  }
  // Umeyama's closed form (SVD of the cross-covariance, reflection excluded), as evo's
  // geometry.umeyama_alignment.
  const Eigen::Matrix4d m = Eigen::umeyama(q, p, alignment == TrajectoryAlignment::kSim3);
  transform.scale = alignment == TrajectoryAlignment::kSim3 ? std::cbrt(m.topLeftCorner<3, 3>().determinant()) : 1.0;
  transform.rotation = m.topLeftCorner<3, 3>() / transform.scale;
  transform.translation = m.topRightCorner<3, 1>();
  return transform;
}

AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(const std::vector<Eigen::Isometry3d>& truth,
                                                       const std::vector<Eigen::Isometry3d>& estimate,
                                                       TrajectoryAlignment alignment) {
  CheckTrajectories(truth.size(), estimate.size(), "ComputeAbsoluteTrajectoryError");
  std::vector<Eigen::Vector3d> p, q;
  p.reserve(truth.size());
  q.reserve(truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k) {
    p.push_back(truth[k].translation());
    q.push_back(estimate[k].translation());
  }
  AbsoluteTrajectoryError ate;
  ate.num_poses = static_cast<int>(truth.size());
  ate.alignment = alignment;
  ate.transform = AlignTrajectory(p, q, alignment);
  std::vector<double> errors(p.size());
  double sum = 0.0, sum_sq = 0.0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Eigen::Vector3d aligned = ate.transform.scale * (ate.transform.rotation * q[k]) + ate.transform.translation;
    errors[k] = (p[k] - aligned).norm();
    sum += errors[k];
    sum_sq += errors[k] * errors[k];
    ate.max_m = std::max(ate.max_m, errors[k]);
  }
  const double n = static_cast<double>(errors.size());
  ate.rmse_m = std::sqrt(sum_sq / n);
  ate.mean_m = sum / n;
  std::sort(errors.begin(), errors.end());
  const std::size_t mid = errors.size() / 2;
  ate.median_m = errors.size() % 2 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return ate;
}

void RelativePoseErrorOptions::Check() const {
  std::string errors;
  if (!(delta_m > 0.0) || !std::isfinite(delta_m)) errors += " delta_m must be > 0 metres (got " + std::to_string(delta_m) + ");";
  if (step < 1) errors += " step must be >= 1 (got " + std::to_string(step) + ");";
  if (!errors.empty()) throw InvalidArgumentError("invalid relative pose error options:" + errors);
}

RelativeTrajectoryError ComputeRelativeTrajectoryError(const std::vector<Eigen::Isometry3d>& truth,
                                                       const std::vector<Eigen::Isometry3d>& estimate,
                                                       const RelativePoseErrorOptions& options) {
  options.Check();
  CheckTrajectories(truth.size(), estimate.size(), "ComputeRelativeTrajectoryError");
  for (std::size_t k = 0; k < truth.size(); ++k) {
    if (!IsFinite(truth[k]) || !IsFinite(estimate[k])) {
      throw InvalidArgumentError("ComputeRelativeTrajectoryError: pose " + std::to_string(k) + " is not finite");
    }
  }
  // Path distance along the truth from pose 0.
  std::vector<double> along(truth.size(), 0.0);
  for (std::size_t k = 1; k < truth.size(); ++k)
    along[k] = along[k - 1] + (truth[k].translation() - truth[k - 1].translation()).norm();
  RelativeTrajectoryError rpe;
  rpe.delta_m = options.delta_m;
  double t_sq = 0, t_sum = 0, t_pct = 0, r_sq = 0, r_sum = 0, r_per_m = 0;
  std::size_t j = 0;
  for (std::size_t i = 0; i < truth.size(); i += static_cast<std::size_t>(options.step)) {
    j = std::max(j, i);
    while (j < truth.size() && along[j] - along[i] < options.delta_m) ++j;
    if (j == truth.size()) break;  // and every later start too: the path ends
    const double length = along[j] - along[i];
    const Eigen::Isometry3d true_rel = truth[i].inverse() * truth[j];
    const Eigen::Isometry3d est_rel = estimate[i].inverse() * estimate[j];
    const Eigen::Isometry3d e = est_rel.inverse() * true_rel;
    const double t = e.translation().norm();
    const double r = AngleDeg(e.linear());
    ++rpe.num_pairs;
    t_sq += t * t;
    t_sum += t;
    t_pct += 100.0 * t / length;
    r_sq += r * r;
    r_sum += r;
    r_per_m += r / length;
  }
  if (rpe.num_pairs == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    rpe.translation_rmse_m = rpe.translation_mean_m = rpe.translation_percent = nan;
    rpe.rotation_rmse_deg = rpe.rotation_mean_deg = rpe.rotation_deg_per_m = nan;
    return rpe;
  }
  const double n = rpe.num_pairs;
  rpe.translation_rmse_m = std::sqrt(t_sq / n);
  rpe.translation_mean_m = t_sum / n;
  rpe.translation_percent = t_pct / n;
  rpe.rotation_rmse_deg = std::sqrt(r_sq / n);
  rpe.rotation_mean_deg = r_sum / n;
  rpe.rotation_deg_per_m = r_per_m / n;
  return rpe;
}

}  // namespace loopdetect
