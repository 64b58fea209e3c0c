#include "loopdetect/verification/absolute_pose.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "loopdetect/verification/usac.h"

namespace loopdetect::internal {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;  // radians

cv::Matx33d CameraMatrix(const CameraIntrinsics& K) { return {K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0}; }

// Unit ray of pixel p in world coordinates.
Eigen::Vector3d WorldRay(const CameraIntrinsics& K, const CameraPose& pose, const Eigen::Vector2d& p) {
  return (pose.rotation * Eigen::Vector3d((p.x() - K.cx) / K.fx, (p.y() - K.cy) / K.fy, 1.0)).normalized();
}

double ReprojectionError(const CameraIntrinsics& K, const CameraPose& pose, const Eigen::Vector3d& x,
                         const Eigen::Vector2d& pixel) {
  const std::optional<Eigen::Vector2d> p = Project(K, pose, x);
  return p ? (*p - pixel).norm() : std::numeric_limits<double>::infinity();
}

// OpenCV's (rvec, tvec) maps world to camera: x_camera = R(rvec) x_world + tvec.
CameraPose FromRodrigues(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d world_to_camera;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    t(i) = tvec.at<double>(i);
    for (int j = 0; j < 3; ++j) world_to_camera(i, j) = r.at<double>(i, j);
  }
  CameraPose pose;
  pose.rotation = world_to_camera.transpose();
  pose.centre = -pose.rotation * t;
  return pose;
}

int CountInliers(const CameraIntrinsics& K, const CameraPose& pose, const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector2d>& pixels, double threshold_px, std::vector<bool>* inlier) {
  int count = 0;
  inlier->assign(points.size(), false);
  for (std::size_t i = 0; i < points.size(); ++i)
    if (ReprojectionError(K, pose, points[i], pixels[i]) <= threshold_px) {
      (*inlier)[i] = true;
      ++count;
    }
  return count;
}

// Derivatives of the pixel where camera `pose` sees world point x: in x (2x3) and in the pose
// (2x6, PoseCovariance's order). With x_c = R^T (x - c), R' = R Exp(d) turns x_c into
// Exp(-d) x_c = x_c + [x_c]_x d, and c' = c + e into x_c - R^T e.
struct ProjectionJacobian {
  bool valid = false;  // x in front of the camera
  Eigen::Matrix<double, 2, 3> point;
  Eigen::Matrix<double, 2, 6> pose;
};

ProjectionJacobian Differentiate(const CameraIntrinsics& K, const CameraPose& pose, const Eigen::Vector3d& x) {
  ProjectionJacobian j;
  const Eigen::Vector3d c = pose.rotation.transpose() * (x - pose.centre);
  if (!(c.z() > 1e-9)) return j;
  Eigen::Matrix<double, 2, 3> d;
  d << K.fx / c.z(), 0.0, -K.fx * c.x() / (c.z() * c.z()), 0.0, K.fy / c.z(), -K.fy * c.y() / (c.z() * c.z());
  Eigen::Matrix3d skew;
  skew << 0.0, -c.z(), c.y(), c.z(), 0.0, -c.x(), -c.y(), c.x(), 0.0;
  j.valid = true;
  j.point = d * pose.rotation.transpose();
  j.pose.leftCols<3>() = d * skew;
  j.pose.rightCols<3>() = -j.point;
  return j;
}

// The maximum-likelihood pose given the points' uncertainty, from `start` (the consensus pose):
// Gauss-Newton on sum r^T C^-1 r, C = I + J_x P J_x^T per correspondence (per unit pixel
// variance), over the correspondences within the 99 % region of their own C scaled by the pixel
// variance (chi-square, 2 degrees of freedom: 9.21), re-selected each iteration. The pixel
// variance starts robust (median of r^T C^-1 r over the consensus inliers / 1.386, chi-square's
// median) and is then the selected set's mean over 2m - 6 degrees of freedom. Its covariance is
// the inverse information, sigma^2 (sum J^T C^-1 J)^-1. False when fewer than `min_inliers` are
// selected or the information is singular.
bool WeightedRefinement(const CameraIntrinsics& K, const CameraPose& start, const std::vector<Eigen::Vector3d>& points,
                        const std::vector<Eigen::Vector2d>& pixels, const std::vector<Eigen::Matrix3d>& point_covariances,
                        const std::vector<bool>& consensus, int min_inliers, CameraPose* pose, std::vector<bool>* selected,
                        PoseCovariance* covariance, double* sigma_px) {
  constexpr double kGate = 9.21;
  constexpr int kIterations = 10;
  const std::size_t n = points.size();
  *pose = start;
  struct Term {
    bool valid = false;
    ProjectionJacobian j;
    Eigen::Vector2d r;
    Eigen::Matrix2d c_inverse;
    double m = 0.0;  // r^T C^-1 r
  };
  std::vector<Term> terms(n);
  auto linearise = [&](const CameraPose& at) {
    for (std::size_t i = 0; i < n; ++i) {
      Term& t = terms[i];
      t.j = Differentiate(K, at, points[i]);
      const std::optional<Eigen::Vector2d> p = Project(K, at, points[i]);
      t.valid = t.j.valid && p.has_value();
      if (!t.valid) continue;
      Eigen::Matrix2d c = Eigen::Matrix2d::Identity();
      if (!point_covariances.empty()) c += t.j.point * point_covariances[i] * t.j.point.transpose();
      t.c_inverse = c.inverse();
      t.r = *p - pixels[i];
      t.m = t.r.dot(t.c_inverse * t.r);
    }
  };
  linearise(*pose);
  std::vector<double> m;
  for (std::size_t i = 0; i < n; ++i)
    if (consensus[i] && terms[i].valid) m.push_back(terms[i].m);
  if (m.size() < 4) return false;
  std::nth_element(m.begin(), m.begin() + static_cast<std::ptrdiff_t>(m.size() / 2), m.end());
  double variance = std::max(m[m.size() / 2] / 1.386, 1e-6);
  PoseCovariance information = PoseCovariance::Zero();
  int count = 0;
  for (int iteration = 0; iteration <= kIterations; ++iteration) {
    information.setZero();
    Eigen::Matrix<double, 6, 1> gradient = Eigen::Matrix<double, 6, 1>::Zero();
    double chi2 = 0.0;
    count = 0;
    selected->assign(n, false);
    for (std::size_t i = 0; i < n; ++i) {
      const Term& t = terms[i];
      if (!t.valid || t.m > kGate * variance) continue;
      (*selected)[i] = true;
      information += t.j.pose.transpose() * t.c_inverse * t.j.pose;
      gradient += t.j.pose.transpose() * t.c_inverse * t.r;
      chi2 += t.m;
      ++count;
    }
    if (count < std::max(4, min_inliers)) return false;
    variance = std::max(chi2 / (2.0 * count - 6.0), 1e-6);
    if (iteration == kIterations) break;
    const Eigen::FullPivLU<PoseCovariance> lu(information);
    if (lu.rank() < 6) return false;
    const Eigen::Matrix<double, 6, 1> step = -lu.solve(gradient);
    if (!step.allFinite()) return false;
    const Eigen::Vector3d w = step.head<3>();
    if (w.norm() > 0.0) pose->rotation = pose->rotation * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    pose->centre += step.tail<3>();
    linearise(*pose);
    if (step.head<3>().norm() < 1e-10 && step.tail<3>().norm() < 1e-9) {
      iteration = kIterations - 1;  // converged: one more pass for the final selection and variance
    }
  }
  const Eigen::FullPivLU<PoseCovariance> lu(information);
  if (lu.rank() < 6) return false;
  *covariance = variance * lu.inverse();
  *covariance = 0.5 * (*covariance + covariance->transpose()).eval();
  *sigma_px = std::sqrt(variance);
  return covariance->allFinite() && pose->centre.allFinite();
}

}  // namespace

std::optional<Eigen::Vector2d> Project(const CameraIntrinsics& K, const CameraPose& pose, const Eigen::Vector3d& x) {
  const Eigen::Vector3d c = pose.rotation.transpose() * (x - pose.centre);
  if (!(c.z() > 1e-9)) return std::nullopt;
  return Eigen::Vector2d(K.fx * c.x() / c.z() + K.cx, K.fy * c.y() / c.z() + K.cy);
}

std::optional<Eigen::Vector3d> Triangulate(const CameraIntrinsics& K, const CameraPose& a, const Eigen::Vector2d& pa,
                                           const CameraPose& b, const Eigen::Vector2d& pb,
                                           const TriangulationOptions& options) {
  const Eigen::Vector3d da = WorldRay(K, a, pa), db = WorldRay(K, b, pb), w = a.centre - b.centre;
  // Closest approach of a.centre + s da and b.centre + t db (unit directions).
  const double c = da.dot(db), d = da.dot(w), e = db.dot(w), denominator = 1.0 - c * c;
  if (!(denominator > 1e-12)) return std::nullopt;  // parallel rays
  const double s = (c * e - d) / denominator, t = (e - c * d) / denominator;
  if (!(s > 0.0) || !(t > 0.0)) return std::nullopt;
  const Eigen::Vector3d x = 0.5 * ((a.centre + s * da) + (b.centre + t * db));
  const Eigen::Vector3d xa = (x - a.centre).normalized(), xb = (x - b.centre).normalized();
  if (xa.dot(xb) > std::cos(options.min_parallax_deg * kDegree)) return std::nullopt;
  if (ReprojectionError(K, a, x, pa) > options.max_reprojection_px ||
      ReprojectionError(K, b, x, pb) > options.max_reprojection_px)
    return std::nullopt;
  return x;
}

Eigen::Matrix3d TriangulationCovariance(const CameraIntrinsics& K, const CameraPose& a, const CameraPose& b,
                                        const Eigen::Vector3d& x) {
  const ProjectionJacobian ja = Differentiate(K, a, x), jb = Differentiate(K, b, x);
  if (!ja.valid || !jb.valid) return Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d information = ja.point.transpose() * ja.point + jb.point.transpose() * jb.point;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(information);
  if (lu.rank() < 3) return Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d covariance = lu.inverse();
  return covariance.allFinite() ? covariance : Eigen::Matrix3d::Zero();
}

AbsolutePose EstimateAbsolutePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector2d>& pixels, const AbsolutePoseOptions& options,
                                  const std::vector<Eigen::Matrix3d>& point_covariances) {
  AbsolutePose out;
  const std::size_t n = points.size();
  out.inlier.assign(n, false);
  if (pixels.size() != n || (!point_covariances.empty() && point_covariances.size() != n) ||
      n < static_cast<std::size_t>(std::max(4, options.min_inliers)))
    return out;
  cv::Mat object(static_cast<int>(n), 3, CV_64F), image(static_cast<int>(n), 2, CV_64F);
  for (int i = 0; i < static_cast<int>(n); ++i) {
    for (int j = 0; j < 3; ++j) object.at<double>(i, j) = points[static_cast<std::size_t>(i)](j);
    for (int j = 0; j < 2; ++j) image.at<double>(i, j) = pixels[static_cast<std::size_t>(i)](j);
  }
  const cv::UsacParams params =
      SeededUsacParams(options.threshold_px, options.confidence, options.max_iterations, options.seed, 0x50);
  cv::Mat k(CameraMatrix(K)), rvec, tvec, mask;
  try {
    if (!cv::solvePnPRansac(object, image, k, cv::noArray(), rvec, tvec, mask, params)) return out;
  } catch (const cv::Exception&) {
    return out;  // degenerate input: no model
  }
  if (rvec.total() != 3 || tvec.total() != 3) return out;
  rvec.convertTo(rvec, CV_64F);
  tvec.convertTo(tvec, CV_64F);
  CameraPose pose = FromRodrigues(rvec, tvec);
  std::vector<bool> inlier;
  int count = CountInliers(K, pose, points, pixels, options.threshold_px, &inlier);
  // Levenberg-Marquardt on our inliers; kept when it explains at least as many.
  if (count >= 4) {
    cv::Mat in_object, in_image;
    for (int i = 0; i < static_cast<int>(n); ++i)
      if (inlier[static_cast<std::size_t>(i)]) {
        in_object.push_back(object.row(i));
        in_image.push_back(image.row(i));
      }
    cv::Mat r2 = rvec.clone(), t2 = tvec.clone();
    try {
      cv::solvePnPRefineLM(in_object, in_image, k, cv::noArray(), r2, t2);
      const CameraPose refined = FromRodrigues(r2, t2);
      std::vector<bool> refined_inlier;
      const int refined_count = CountInliers(K, refined, points, pixels, options.threshold_px, &refined_inlier);
      if (refined_count >= count && refined.centre.allFinite()) {
        pose = refined;
        count = refined_count;
        inlier = refined_inlier;
      }
    } catch (const cv::Exception&) {
    }
  }
  if (count < options.min_inliers || !pose.centre.allFinite() || !pose.rotation.allFinite()) return out;
  out.weighted = WeightedRefinement(K, pose, points, pixels, point_covariances, inlier, options.min_inliers, &out.weighted_pose,
                                    &out.weighted_inlier, &out.covariance, &out.sigma_px);
  if (!out.weighted) {
    out.weighted_pose = pose;
    out.weighted_inlier.assign(n, false);
    out.covariance.setZero();
    out.sigma_px = 0.0;
  }
  out.found = true;
  out.pose = pose;
  out.num_inliers = count;
  out.inlier = std::move(inlier);
  return out;
}

}  // namespace loopdetect::internal
