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

// First-order covariance of the point x that cameras a and b see, per unit pixel variance (1 px
// of independent noise on each coordinate of both pixels): (J_a^T J_a + J_b^T J_b)^-1 with J the
// 2x3 derivative of a camera's projection at x. Grows with the square of depth over parallax.
// Zero when x is not in front of both cameras or the rays are parallel (no finite covariance).
Eigen::Matrix3d TriangulationCovariance(const CameraIntrinsics& K, const CameraPose& a, const CameraPose& b,
                                        const Eigen::Vector3d& x);

struct AbsolutePoseOptions {
  double threshold_px = 3.0;  // reprojection error of an inlier, pixels (> 0)
  double confidence = 0.999;  // RANSAC confidence, (0, 1)
  int max_iterations = 1000;  // RANSAC cap (>= 1)
  int min_inliers = 12;       // fewer inliers: not found (>= 4)
  std::uint64_t seed = 0;     // RANSAC sampling
};

// A pose's 6x6 covariance, in this order: rotation (radians; a perturbation on the right,
// R' = R Exp(d), in the camera's own axes), then centre (metres, world axes).
using PoseCovariance = Eigen::Matrix<double, 6, 6>;

struct AbsolutePose {
  bool found = false;
  CameraPose pose;           // of the camera that sees pixels[i] at points[i]
  int num_inliers = 0;       // correspondences within threshold_px of the refined pose
  std::vector<bool> inlier;  // per correspondence (all false when !found)
  // The maximum-likelihood refinement of `pose` given the points' uncertainty (P, per unit pixel
  // variance, from point_covariances): Gauss-Newton on sum r^T C^-1 r with C = I + J_x P J_x^T
  // (the pixel's own noise and the point's seen through this camera), over the correspondences
  // within the 99 % region of sigma_px^2 C, re-selected each iteration. The consensus pose's
  // fixed 3 px keeps only the points whose triangulation error happens to be small in this view
  // and fits them exactly: its error is several times what any least-squares covariance over
  // those inliers says (test). `pose` and `inlier` stay the consensus (the decisions use them);
  // this is the pose a back end gets, with its covariance sigma_px^2 (sum J^T C^-1 J)^-1,
  // sigma_px estimated from the selected residuals. Leaves out: odometry error between the old
  // frames, correlations between points. False (weighted_pose = pose, covariance zero) when fewer
  // than min_inliers are selected or they do not fix all six degrees of freedom.
  bool weighted = false;
  CameraPose weighted_pose;
  std::vector<bool> weighted_inlier;
  PoseCovariance covariance = PoseCovariance::Zero();
  double sigma_px = 0.0;  // estimated pixel noise, pixels
};

// Pose of the camera that sees world point points[i] at pixel pixels[i]. point_covariances: each
// point's covariance per unit pixel variance (TriangulationCovariance), or empty for exact points.
// Deterministic in the inputs and seed (no global RNG); thread-safe. Fewer than max(4,
// min_inliers) correspondences or degenerate ones: not found.
AbsolutePose EstimateAbsolutePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector2d>& pixels, const AbsolutePoseOptions& options,
                                  const std::vector<Eigen::Matrix3d>& point_covariances = {});

}  // namespace loopdetect::internal
