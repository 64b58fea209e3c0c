// Two-view epipolar geometry for geometric verification (internal): seeded RANSAC fundamental
// matrix (OpenCV USAC), pose from the essential matrix (OpenCV) and its Ceres refinement.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "loopdetect/camera.h"

namespace loopdetect::internal {

struct FundamentalRansacOptions {
  double threshold_px = 2.0;  // Sampson distance, pixels
  double confidence = 0.99;
  int max_iterations = 1000;
  std::uint64_t seed = 0;
};

struct FundamentalEstimate {
  bool found = false;
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();  // x2^T F x1 = 0, unit Frobenius norm
  std::vector<bool> inlier;                     // per correspondence (all false when !found)
};

// [t]x, the cross-product matrix: Skew(t) * v = t x v.
Eigen::Matrix3d Skew(const Eigen::Vector3d& t);

// Normalised homogeneous coordinates K^-1 (u, v, 1) of pixel p.
inline Eigen::Vector3d NormalisedPoint(const CameraIntrinsics& K, const Eigen::Vector2d& p) {
  return Eigen::Vector3d((p.x() - K.cx) / K.fx, (p.y() - K.cy) / K.fy, 1.0);
}

// Signed Sampson distance of (x1, x2) to F, pixels: x2^T F x1 / |(F x1)_xy, (F^T x2)_xy|.
double SampsonDistance(const Eigen::Matrix3d& F, const Eigen::Vector2d& x1, const Eigen::Vector2d& x2);

// RANSAC on correspondences points1[i] <-> points2[i] (at least 8). Inliers are the
// correspondences within threshold_px of the returned F (Sampson distance). Deterministic in the
// inputs and seed; thread-safe.
FundamentalEstimate EstimateFundamentalRansac(const std::vector<Eigen::Vector2d>& points1,
                                              const std::vector<Eigen::Vector2d>& points2,
                                              const FundamentalRansacOptions& options);

struct RelativePose {
  bool found = false;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // X2 = R X1 + s t
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // unit
  int num_cheiral = 0;                                     // points in front of both cameras
};

// Candidate starting poses for the refinement: the decompositions of essential matrices whose
// triangulated points lie in front of both cameras (the cv::recoverPose rule), kept when at
// least 5 correspondences are in front, from E = K^T F K and from `num_essential_ransacs` seeded
// five-point USAC essential matrices (threshold, confidence and iterations of `ransac`, seeds
// derived from ransac.seed) on the same correspondences; near-duplicates removed. E = K^T F K
// alone is a poor start: F is estimated without the calibrated constraint and projecting it onto
// the essential manifold can move t by tens of degrees, after which the refinement can stall in
// a local minimum. The RANSAC runs go on up to num_threads threads; the result does not depend on
// how many.
std::vector<RelativePose> InitialPoses(const Eigen::Matrix3d& F, const CameraIntrinsics& K,
                                       const std::vector<Eigen::Vector2d>& points1,
                                       const std::vector<Eigen::Vector2d>& points2,
                                       const FundamentalRansacOptions& ransac, int num_essential_ransacs,
                                       int num_threads = 1);

// Replaces *pose by the decomposition of [t]x R that puts the most correspondences in front of
// both cameras (fixes the sign of t and the twisted pair); false (pose unchanged) when fewer than
// 5 are in front.
bool DisambiguatePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points1,
                      const std::vector<Eigen::Vector2d>& points2, RelativePose* pose);

struct PoseRefinementOptions {
  int max_iterations = 50;
  double loss_scale_px = 1.0;  // Huber scale on the Sampson distance
};

struct PoseRefinementSummary {
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int iterations = 0;
};

// One correspondence in normalised coordinates, with what its Sampson residual needs.
struct SampsonPoint {
  SampsonPoint(const CameraIntrinsics& K, const Eigen::Vector2d& p1, const Eigen::Vector2d& p2);
  double inv_fx, inv_fy;
  Eigen::Vector3d x1, x2;  // K^-1 (u, v, 1)
};

// Signed Sampson distance (pixels) of the correspondence to F = K^-T [t]x R(q) K^-1, with
// q = (w, x, y, z) a quaternion of any non-zero norm and t = translation (3): the same value as
// SampsonDistance(F, p1, p2). When dr_dq (4) / dr_dt (3) are not null they receive the
// derivatives of that value with respect to q and t.
double SampsonResidual(const SampsonPoint& point, const double* q, const double* t, double* dr_dq, double* dr_dt);

// Minimises 0.5 * sum Huber(Sampson(K^-T [t]x R K^-1; x1_i, x2_i)^2) over R in SO(3) (unit
// quaternion manifold) and t on the unit sphere. Updates *pose in place; single-threaded and
// silent.
PoseRefinementSummary RefinePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points1,
                                 const std::vector<Eigen::Vector2d>& points2, const PoseRefinementOptions& options,
                                 RelativePose* pose);

// Uncertainty of a refined pose from the Gauss-Newton information of the same robust Sampson
// cost: covariance = sigma^2 (J^T W J)^-1 in the tangent space of the pose, with W the Huber
// weights (min(1, loss_scale / |r|)) and sigma^2 = sum w r^2 / (n - 5) the residual variance the
// inliers show (pixels^2). Parameters: rotation vector d_theta (R = exp([d_theta]x) R_hat,
// radians) then the translation direction t = normalise(t_hat + basis * d_t). False (outputs
// unchanged) with fewer than 6 points or a singular information matrix.
struct PoseCovariance {
  Eigen::Matrix<double, 5, 5> covariance = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 3, 2> translation_basis = Eigen::Matrix<double, 3, 2>::Zero();
  double sigma_px = 0.0;
};
bool EstimatePoseCovariance(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points1,
                            const std::vector<Eigen::Vector2d>& points2, double loss_scale_px, const RelativePose& pose,
                            PoseCovariance* out);

}  // namespace loopdetect::internal
