// Geometric verification of a loop candidate: descriptor matching (through the vocabulary's direct
// index, or all pairs), a fundamental matrix by seeded RANSAC, and, when the camera intrinsics are
// known, the relative pose (rotation + unit translation) refined with Ceres for a SLAM back end.
//
// OpenCV is used inside the implementation only; this header exposes Eigen and our own types.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "loopdetect/bow_vector.h"
#include "loopdetect/camera.h"
#include "loopdetect/features.h"

namespace loopdetect {

enum class MatchingMethod {
  // Compare only features that fall under the same vocabulary node of the direct index
  // (DBoW2 / DLoopDetector). Needs both images' FeatureVectors.
  kDirectIndex,
  // Compare every query feature with every match feature (slower, FeatureVectors ignored).
  kExhaustive,
  // No geometric check: every candidate is accepted (see GeometricVerificationResult).
  kNone,
};

std::string ToString(MatchingMethod method);  // "direct_index", "exhaustive", "none"
// Parses the names above (case-insensitive, '-' accepted for '_'); InvalidArgumentError listing
// the valid names otherwise.
MatchingMethod ParseMatchingMethod(const std::string& name);

struct GeometricVerificationOptions {
  MatchingMethod method = MatchingMethod::kDirectIndex;
  // Matches farther than this are rejected, bits of a 256-bit ORB descriptor (0..256); other
  // binary widths scale it (BRISK 512 bits: twice as many), float descriptors have no bound and
  // rely on the ratio test.
  int max_hamming = 50;
  // Lowe ratio test: a match is kept when best <= ratio * second best (Hamming or L2 distances of
  // the two nearest candidates), in (0, 1]. 0.6 is DLoopDetector's default. A query feature with a
  // single candidate has no second best and passes (DLoopDetector does the same); one whose two
  // best candidates are both at distance 0 is ambiguous and rejected.
  double ratio = 0.6;
  // Also require that the query feature is the best candidate of its match feature (cross-check,
  // searched over the same candidate sets).
  bool mutual = false;
  // RANSAC inlier threshold on the Sampson distance to the epipolar geometry, pixels (> 0).
  double ransac_threshold_px = 2.0;
  // Probability that RANSAC draws at least one outlier-free sample, in (0, 1).
  double ransac_confidence = 0.99;
  // Cap on RANSAC iterations (>= 1).
  int ransac_max_iterations = 1000;
  // Seed of every random step (RANSAC sampling). Same inputs + options -> same result, on any
  // thread and whatever other threads do.
  std::uint64_t seed = 0;
  // A candidate is a loop when the fundamental matrix has at least this many inliers (>= 8).
  // On its own this is a weak test when many matches are wrong: F has 7 degrees of freedom, so
  // RANSAC always explains 7 matches and then collects chance agreements (2 px threshold: 100
  // uniformly random matches give 10-14 inliers; on the different-place EuRoC pairs of the tests,
  // matched with ratio 0.9 and 80 bits, 55-70 matches give 13-21). The strict default matching
  // (ratio 0.6, 50 bits) leaves those pairs with no match at all; with lenient matching, also set
  // min_inlier_ratio.
  int min_inliers = 12;
  // ... and at least this fraction of the matches are inliers, in [0, 1]; 0 disables the test
  // (DLoopDetector has none). On the EuRoC pairs of the tests, with ratio 0.9 and 80 bits, true
  // revisits have 0.5-0.75 and different places 0.2-0.3.
  double min_inlier_ratio = 0.0;
  // When intrinsics are passed to Verify: recover R, t from the essential matrix and refine them.
  bool estimate_pose = true;
  // Seeded five-point RANSAC runs (seeds derived from `seed`) on the inliers whose poses, with
  // the one from E = K^T F K, start the refinement (0..64); every start is refined and the lowest
  // final cost wins. On weak geometry (little parallax) a single start often lies in the wrong
  // basin: on the EuRoC revisit of the tests, 1 run leaves 7 of 200 RANSAC seeds more than
  // 10 degrees off, 2 or 3 runs none. Each run costs roughly 0.3 ms plus one refinement.
  int pose_essential_ransacs = 3;
  // Cap on Ceres iterations per start of the pose refinement (>= 0; 0 = keep the best start
  // unrefined, still report its cost).
  int ceres_max_iterations = 50;
  // Scale of the Huber loss on the Sampson residual in the pose refinement, pixels (> 0):
  // residuals below it are weighted quadratically, above it linearly.
  double pose_loss_scale_px = 1.0;
  // Threads of one Verify call for its pose (>= 0; 0 = one per core): the five-point RANSAC runs,
  // then the refinements of the starts, run side by side. Results do not depend on it (every
  // run and start is seeded and kept in its slot). Worth it when Verify is on the critical path
  // and a core is idle, e.g. a detector whose frames are extracted on another thread waits for
  // its verification in a loop segment; 1 spawns no thread. Threads are started twice per call
  // (RANSAC runs, then refinements; ~0.05 ms each against 1-4 ms of pose work), not pooled.
  int num_threads = 1;

  // Throws InvalidArgumentError listing every out-of-range field.
  void Check() const;
};

// One descriptor match: query feature `query_index` with match feature `match_index`.
struct FeatureMatch {
  int query_index = -1;
  int match_index = -1;
  int hamming = 0;  // bits (binary descriptors; 0 for float ones)
  float l2 = 0.f;   // L2 distance (float descriptors; 0 for binary ones)

  friend bool operator==(const FeatureMatch& a, const FeatureMatch& b) {
    return a.query_index == b.query_index && a.match_index == b.match_index && a.hamming == b.hamming && a.l2 == b.l2;
  }
};

enum class VerificationStatus {
  kOk,              // verified: num_inliers >= min_inliers (and >= min_inlier_ratio * num_matches)
  kTooFewMatches,   // fewer than 8 matches survived the tests: no fundamental matrix tried
  kTooFewInliers,   // RANSAC found no model, or one with fewer than min_inliers inliers (or
                    // below min_inlier_ratio of the matches)
  kSkipped,         // MatchingMethod::kNone: accepted without any check
};
std::string ToString(VerificationStatus status);  // "ok", "too_few_matches", "too_few_inliers", "skipped"

// Every field is always set; fields that do not apply keep the defaults shown.
struct GeometricVerificationResult {
  bool verified = false;
  VerificationStatus status = VerificationStatus::kTooFewMatches;
  // Matches that passed the ratio / Hamming / uniqueness (/ mutual) tests; -1 for kNone.
  int num_matches = 0;
  // Inliers of the fundamental matrix; 0 when no model was estimated, -1 for kNone.
  int num_inliers = 0;
  // x_match^T F x_query = 0 for pixel coordinates x = (column, row, 1); unit Frobenius norm.
  // Zero when no model was estimated.
  Eigen::Matrix3d fundamental = Eigen::Matrix3d::Zero();
  // The inlier matches, ascending by query_index (empty unless a model was estimated).
  std::vector<FeatureMatch> inliers;

  // Relative pose, set only when verified, intrinsics were given, estimate_pose is on and a pose
  // with at least 5 inliers in front of both cameras was found. It maps query-camera coordinates
  // to match-camera coordinates: X_match = rotation * X_query + translation * s for an unknown
  // scale s > 0 (monocular), with |translation| = 1. Estimated from the fundamental inliers by
  // multi-start Ceres refinement (see pose_essential_ransacs), sign of t and twisted pair chosen
  // by cheirality afterwards. Its accuracy is that of the keypoints: they must be undistorted.
  bool has_pose = false;
  // [translation]_x * rotation (zero when !has_pose).
  Eigen::Matrix3d essential = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  // Ceres cost (0.5 * sum of Huber-robustified squared Sampson distances, pixels^2) over the
  // inliers, before and after refinement, of the start that reached the lowest final cost; 0 when
  // !has_pose.
  double pose_initial_cost = 0.0;
  double pose_final_cost = 0.0;
  int pose_iterations = 0;  // Ceres iterations of that start, successful or not (0 when !has_pose)
  // Inliers whose triangulation with the final pose lies in front of both cameras (0 when
  // !has_pose).
  int pose_num_cheiral = 0;
  // Uncertainty of the pose for a back end (set with has_pose unless the inliers are degenerate):
  // covariance of (d_theta, d_t) where the rotation is exp([d_theta]x) * rotation (d_theta in
  // radians, in match-camera coordinates) and the translation direction is
  // normalise(translation + translation_basis * d_t) (d_t: 2 tangent coordinates, about radians
  // of direction). From the Gauss-Newton information of the robust Sampson cost, scaled by the
  // inliers' own residual variance pose_sigma_px^2, so it shrinks with more and better inliers.
  // Invert it for an information matrix.
  bool has_pose_covariance = false;
  Eigen::Matrix<double, 5, 5> pose_covariance = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 3, 2> translation_basis = Eigen::Matrix<double, 3, 2>::Zero();
  double pose_sigma_px = 0.0;  // RMS Huber-weighted Sampson distance of the inliers, pixels
};

class GeometricVerifier {
 public:
  // Throws InvalidArgumentError (options.Check()).
  explicit GeometricVerifier(const GeometricVerificationOptions& options = {});

  // Verifies that `match` (an earlier image) shows the same place as `query`. Keypoints are pixel
  // coordinates; for the pose they must be undistorted to the pinhole `intrinsics` (the
  // fundamental matrix tolerates mild distortion, the pose does not: on EuRoC, raw keypoints put
  // the rotation ~19 degrees off). The direct indices are used only by kDirectIndex and must come
  // from the same vocabulary at the same level. Throws InvalidArgumentError when a Features has
  // keypoints.size() != descriptors.size(), when a direct index used is malformed (offsets,
  // node order, a feature listed twice) or names a feature index outside its Features, or when
  // `intrinsics` is given but not valid(). Empty Features are not an error: the result is
  // kTooFewMatches. kNone examines no input. Thread-safe: a const method on immutable state; the
  // result depends only on the arguments and options (seed), not on other threads or on OpenCV's
  // global RNG.
  GeometricVerificationResult Verify(const Features& query, const FeatureVector& query_direct_index,
                                     const Features& match, const FeatureVector& match_direct_index,
                                     const std::optional<CameraIntrinsics>& intrinsics = std::nullopt) const;

  // Descriptor matching only (the first stage of Verify, same tests and exceptions), ascending by
  // query_index. For kNone, returns no match.
  std::vector<FeatureMatch> Match(const Features& query, const FeatureVector& query_direct_index,
                                  const Features& match, const FeatureVector& match_direct_index) const;

  const GeometricVerificationOptions& options() const { return options_; }

 private:
  GeometricVerificationOptions options_;
};

}  // namespace loopdetect
