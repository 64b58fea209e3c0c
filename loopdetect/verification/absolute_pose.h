// Metric structure and absolute pose (internal): points triangulated from two cameras whose poses
// are known in metres (an odometry's, next to each other along a path), and the pose of a third
// camera that sees some of them, by seeded P3P RANSAC (OpenCV USAC) and Levenberg-Marquardt
// refinement. Used to localise a loop's query on the old path in metres (detector/localise.cc).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "loopdetect/camera.h"

namespace loopdetect::internal {

// A camera's pose: x_world = rotation * x_camera + centre (camera-to-world; camera z forward,
// y down, as everywhere in the project).
struct CameraPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // metres
};

// Pixel where `pose`'s camera sees world point x; nothing when x is not in front of it.
std::optional<Eigen::Vector2d> Project(const CameraIntrinsics& K, const CameraPose& pose, const Eigen::Vector3d& x);

struct TriangulationOptions {
  // The two rays must meet at least at this angle, degrees (> 0): a pixel of noise moves the point
  // along the rays by about (1 px / focal) / angle of its depth (1 degree, KITTI's 718 px focal:
  // 8 %). A forward camera's points have little parallax between frames a few metres apart:
  // 2 degrees kept too few of them to localise a third of the loops (KITTI 05, 06 renders).
  double min_parallax_deg = 1.0;
  // The point must reproject within this many pixels into both cameras (> 0).
  double max_reprojection_px = 2.0;
};

// The world point that camera a sees at pixel pa and camera b at pixel pb: the midpoint of the
// rays' closest approach, kept when it is in front of both cameras and passes `options`.
std::optional<Eigen::Vector3d> Triangulate(const CameraIntrinsics& K, const CameraPose& a, const Eigen::Vector2d& pa,
                                           const CameraPose& b, const Eigen::Vector2d& pb,
                                           const TriangulationOptions& options);

struct AbsolutePoseOptions {
  double threshold_px = 3.0;  // reprojection error of an inlier, pixels (> 0)
  double confidence = 0.999;  // RANSAC confidence, (0, 1)
  int max_iterations = 1000;  // RANSAC cap (>= 1)
  int min_inliers = 12;       // fewer inliers: not found (>= 4)
  std::uint64_t seed = 0;     // RANSAC sampling
};

struct AbsolutePose {
  bool found = false;
  CameraPose pose;           // of the camera that sees pixels[i] at points[i]
  int num_inliers = 0;       // correspondences within threshold_px of the refined pose
  std::vector<bool> inlier;  // per correspondence (all false when !found)
};

// Pose of the camera that sees world point points[i] at pixel pixels[i]. Deterministic in the
// inputs and seed (no global RNG); thread-safe. Fewer than max(4, min_inliers) correspondences or
// degenerate ones: not found.
AbsolutePose EstimateAbsolutePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector2d>& pixels, const AbsolutePoseOptions& options);

}  // namespace loopdetect::internal
