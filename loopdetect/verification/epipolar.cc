#include "loopdetect/verification/epipolar.h"

#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "loopdetect/core/parallel.h"
#include "loopdetect/verification/usac.h"

namespace loopdetect::internal {

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;  // radians

cv::Mat ToMat(const std::vector<Eigen::Vector2d>& points) {
  cv::Mat m(static_cast<int>(points.size()), 2, CV_64F);
  for (int i = 0; i < m.rows; ++i) {
    m.at<double>(i, 0) = points[i].x();
    m.at<double>(i, 1) = points[i].y();
  }
  return m;
}

Eigen::Matrix3d ToEigen3x3(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = d.at<double>(r, c);
  return e;
}

cv::Mat ToMat(const Eigen::Matrix3d& e) {
  cv::Mat m(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = e(r, c);
  return m;
}

Eigen::Matrix3d CameraMatrix(const CameraIntrinsics& K) {
  Eigen::Matrix3d k;
  k << K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0;
  return k;
}

// Unit Frobenius norm, sign fixed so that the entry of largest magnitude is positive (F is only
// defined up to scale; this makes equal models compare equal).
Eigen::Matrix3d NormalizeScaleAndSign(const Eigen::Matrix3d& F) {
  const double norm = F.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return Eigen::Matrix3d::Zero();
  Eigen::Matrix3d n = F / norm;
  Eigen::Index r = 0, c = 0;
  n.cwiseAbs().maxCoeff(&r, &c);
  if (n(r, c) < 0.0) n = -n;
  return n;
}

}  // namespace

double SampsonDistance(const Eigen::Matrix3d& F, const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  const Eigen::Vector3d h1(x1.x(), x1.y(), 1.0), h2(x2.x(), x2.y(), 1.0);
  const Eigen::Vector3d l2 = F * h1;              // epipolar line of x1 in image 2
  const Eigen::Vector3d l1 = F.transpose() * h2;  // epipolar line of x2 in image 1
  const double denom = std::sqrt(l2.x() * l2.x() + l2.y() * l2.y() + l1.x() * l1.x() + l1.y() * l1.y());
  if (!(denom > 0.0)) return std::numeric_limits<double>::infinity();
  return h2.dot(l2) / denom;
}

FundamentalEstimate EstimateFundamentalRansac(const std::vector<Eigen::Vector2d>& points1,
                                              const std::vector<Eigen::Vector2d>& points2,
                                              const FundamentalRansacOptions& options) {
  FundamentalEstimate estimate;
  const std::size_t n = points1.size();
  estimate.inlier.assign(n, false);
  if (n < 8 || points2.size() != n) return estimate;

  // USAC (usac.h: seeded, no global RNG); the classic FM_RANSAC also silently switches to LMedS
  // below 15 points.
  const cv::UsacParams params =
      SeededUsacParams(options.threshold_px, options.confidence, options.max_iterations, options.seed, 0x46);

  cv::Mat mask, F;
  try {
    F = cv::findFundamentalMat(ToMat(points1), ToMat(points2), mask, params);
  } catch (const cv::Exception&) {
    return estimate;  // degenerate input (e.g. all points identical): no model
  }
  if (F.rows != 3 || F.cols != 3) return estimate;
  const Eigen::Matrix3d f = NormalizeScaleAndSign(ToEigen3x3(F));
  if (f.isZero(0.0) || !f.allFinite()) return estimate;

  // Inliers by our own definition (Sampson distance <= threshold) so that the contract does not
  // depend on how a given OpenCV version scales its internal threshold.
  int count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool in = std::abs(SampsonDistance(f, points1[i], points2[i])) <= options.threshold_px;
    estimate.inlier[i] = in;
    count += in;
  }
  estimate.found = count > 0;
  estimate.F = f;
  if (!estimate.found) estimate.inlier.assign(n, false);
  return estimate;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& t) {
  Eigen::Matrix3d tx;
  tx << 0.0, -t.z(), t.y(), t.z(), 0.0, -t.x(), -t.y(), t.x(), 0.0;
  return tx;
}

namespace {

// Points farther than this many baselines (|t| = 1) count as at infinity and vote for no
// candidate (cv::recoverPose's distanceThresh default).
constexpr double kMaxDepthInBaselines = 50.0;

// NormalisedPoint of every point.
std::vector<Eigen::Vector3d> Normalise(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size());
  for (const Eigen::Vector2d& p : points) out.push_back(NormalisedPoint(K, p));
  return out;
}

// Correspondences whose two-view triangulation (least squares on d2 x2 = d1 R x1 + t) lies in
// front of both cameras and closer than kMaxDepthInBaselines.
int CountCheiral(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const std::vector<Eigen::Vector3d>& x1,
                 const std::vector<Eigen::Vector3d>& x2) {
  int count = 0;
  for (std::size_t i = 0; i < x1.size(); ++i) {
    const Eigen::Vector3d a = R * x1[i];
    const Eigen::Vector3d& b = x2[i];
    // [a, -b] (d1, d2)^T = -t, normal equations.
    const double aa = a.dot(a), ab = a.dot(b), bb = b.dot(b), at = a.dot(t), bt = b.dot(t);
    const double det = aa * bb - ab * ab;
    if (!(std::abs(det) > 1e-12 * aa * bb)) continue;  // parallel rays: no depth information
    const double d1 = (-at * bb + ab * bt) / det;
    const double d2 = (aa * bt - ab * at) / det;
    const double z1 = d1 * x1[i].z(), z2 = d2 * b.z();
    count += z1 > 0.0 && z2 > 0.0 && z1 < kMaxDepthInBaselines && z2 < kMaxDepthInBaselines;
  }
  return count;
}

// The decomposition of E (up to scale) that puts the most correspondences in front of both
// cameras (same rule as cv::recoverPose, without its per-point SVD triangulation). found when
// at least 5 are in front; the first candidate wins ties.
RelativePose PoseFromEssential(const Eigen::Matrix3d& E, const std::vector<Eigen::Vector3d>& x1,
                               const std::vector<Eigen::Vector3d>& x2) {
  RelativePose pose;
  if (!E.allFinite() || E.isZero(0.0)) return pose;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  if (U.determinant() < 0.0) U = -U;
  if (V.determinant() < 0.0) V = -V;
  Eigen::Matrix3d W;
  W << 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  const Eigen::Matrix3d R1 = U * W * V.transpose(), R2 = U * W.transpose() * V.transpose();
  const Eigen::Vector3d t = U.col(2).normalized();
  const std::pair<Eigen::Matrix3d, Eigen::Vector3d> candidates[4] = {{R1, t}, {R1, -t}, {R2, t}, {R2, -t}};
  int best = -1;
  for (const auto& [R, tc] : candidates) {
    const int good = CountCheiral(R, tc, x1, x2);
    if (good > best) {
      best = good;
      pose.rotation = R;
      pose.translation = tc;
    }
  }
  if (best < 5 || !pose.rotation.allFinite() || !pose.translation.allFinite()) return RelativePose{};
  pose.num_cheiral = best;
  pose.found = true;
  return pose;
}

// One seeded five-point USAC run on the correspondences (restart-th derived seed) and its
// decomposition; not found when RANSAC finds no E or no decomposition has 5 points in front.
RelativePose PoseFromFivePointRansac(const cv::Mat& p1, const cv::Mat& p2, const cv::Mat& k_mat,
                                     const std::vector<Eigen::Vector3d>& x1, const std::vector<Eigen::Vector3d>& x2,
                                     const FundamentalRansacOptions& ransac, int restart) {
  const cv::UsacParams params = SeededUsacParams(ransac.threshold_px, ransac.confidence, ransac.max_iterations,
                                                 ransac.seed, 0x45 + static_cast<std::uint64_t>(restart));
  cv::Mat E;
  try {
    cv::Mat mask;
    E = cv::findEssentialMat(p1, p2, k_mat, k_mat, cv::noArray(), cv::noArray(), mask, params);
  } catch (const cv::Exception&) {
    return RelativePose{};
  }
  // Some solvers return several stacked 3x3 solutions; USAC returns the best one only.
  if (E.rows != 3 || E.cols != 3) return RelativePose{};
  return PoseFromEssential(ToEigen3x3(E), x1, x2);
}

}  // namespace

std::vector<RelativePose> InitialPoses(const Eigen::Matrix3d& F, const CameraIntrinsics& K,
                                       const std::vector<Eigen::Vector2d>& points1,
                                       const std::vector<Eigen::Vector2d>& points2,
                                       const FundamentalRansacOptions& ransac, int num_essential_ransacs,
                                       int num_threads) {
  std::vector<RelativePose> poses;
  if (points1.size() < 5 || points1.size() != points2.size()) return poses;
  const Eigen::Matrix3d k = CameraMatrix(K);
  const std::vector<Eigen::Vector3d> x1 = Normalise(K, points1), x2 = Normalise(K, points2);

  RelativePose from_f = PoseFromEssential(k.transpose() * F * k, x1, x2);
  if (from_f.found) poses.push_back(from_f);

  // Five-point essential matrices, seeded like the fundamental RANSAC (see there for why USAC).
  // Several runs with derived seeds: on weak geometry (small parallax) a single run's E can be
  // off by > 10 degrees and lead the refinement into a local minimum.
  const cv::Mat k_mat = ToMat(k), p1 = ToMat(points1), p2 = ToMat(points2);
  std::vector<RelativePose> from_e(static_cast<std::size_t>(std::max(0, num_essential_ransacs)));
  ParallelForChunks(from_e.size(), num_threads, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t restart = begin; restart < end; ++restart)
      from_e[restart] = PoseFromFivePointRansac(p1, p2, k_mat, x1, x2, ransac, static_cast<int>(restart));
  });
  for (const RelativePose& p : from_e)
    if (p.found) poses.push_back(p);

  // Drop near-duplicates (they refine to the same minimum): rotations within 0.5 degrees and
  // translations within 1 degree up to sign. The first of a group is kept.
  std::vector<RelativePose> distinct;
  const double cos_half_degree = std::cos(0.5 * kDegree), cos_degree = std::cos(kDegree);
  for (const RelativePose& p : poses) {
    bool duplicate = false;
    for (const RelativePose& d : distinct) {
      const double cos_rotation = 0.5 * ((p.rotation * d.rotation.transpose()).trace() - 1.0);
      if (cos_rotation >= cos_half_degree && std::abs(p.translation.dot(d.translation)) >= cos_degree) {
        duplicate = true;
        break;
      }
    }
    if (!duplicate) distinct.push_back(p);
  }
  return distinct;
}

bool DisambiguatePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points1,
                      const std::vector<Eigen::Vector2d>& points2, RelativePose* pose) {
  if (points1.size() < 5 || points1.size() != points2.size()) return false;
  const RelativePose chosen =
      PoseFromEssential(Skew(pose->translation) * pose->rotation, Normalise(K, points1), Normalise(K, points2));
  if (!chosen.found) return false;
  *pose = chosen;
  return true;
}

}  // namespace loopdetect::internal
