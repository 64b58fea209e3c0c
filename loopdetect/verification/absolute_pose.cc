#include "loopdetect/verification/absolute_pose.h"

#include <algorithm>
#include <cmath>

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

AbsolutePose EstimateAbsolutePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector2d>& pixels, const AbsolutePoseOptions& options) {
  AbsolutePose out;
  const std::size_t n = points.size();
  out.inlier.assign(n, false);
  if (pixels.size() != n || n < static_cast<std::size_t>(std::max(4, options.min_inliers))) return out;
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
  out.found = true;
  out.pose = pose;
  out.num_inliers = count;
  out.inlier = std::move(inlier);
  return out;
}

}  // namespace loopdetect::internal
