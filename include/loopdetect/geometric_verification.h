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
  // Matches farther than this are rejected, bits (0..256).
  int max_hamming = 50;
  // Lowe ratio test: a match is kept when best <= ratio * second best (Hamming distances of the
  // two nearest candidates), in (0, 1]. 0.6 is DLoopDetector's default. A query feature with a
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
  int min_inliers = 12;
  // When intrinsics are passed to Verify: recover R, t from the essential matrix and refine them.
  bool estimate_pose = true;
  // Cap on Ceres iterations of the pose refinement (>= 0; 0 = keep the recoverPose estimate,
  // still report its cost).
  int ceres_max_iterations = 50;
  // Scale of the Huber loss on the Sampson residual in the pose refinement, pixels (> 0):
  // residuals below it are weighted quadratically, above it linearly.
  double pose_loss_scale_px = 1.0;

  // Throws InvalidArgumentError listing every out-of-range field.
  void Check() const;
};

// One descriptor match: query feature `query_index` with match feature `match_index`.
struct FeatureMatch {
  int query_index = -1;
  int match_index = -1;
  int hamming = 0;  // bits

  friend bool operator==(const FeatureMatch& a, const FeatureMatch& b) {
    return a.query_index == b.query_index && a.match_index == b.match_index && a.hamming == b.hamming;
  }
};

enum class VerificationStatus {
  kOk,              // verified: num_inliers >= min_inliers
  kTooFewMatches,   // fewer than 8 matches survived the tests: no fundamental matrix tried
  kTooFewInliers,   // RANSAC found no model, or one with fewer than min_inliers inliers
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

  // Relative pose, set only when verified, intrinsics were given, estimate_pose is on and the
  // essential matrix yielded a pose with points in front of both cameras. It maps query-camera
  // coordinates to match-camera coordinates: X_match = rotation * X_query + translation * s for an
  // unknown scale s > 0 (monocular), with |translation| = 1.
  bool has_pose = false;
  // [translation]_x * rotation of the refined pose (zero when !has_pose); the keypoints are taken
  // as already undistorted (pinhole model).
  Eigen::Matrix3d essential = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  // Ceres cost (0.5 * sum of Huber-robustified squared Sampson distances, pixels^2) over the
  // inliers before and after refinement; 0 when !has_pose.
  double pose_initial_cost = 0.0;
  double pose_final_cost = 0.0;
  int pose_iterations = 0;  // Ceres iterations that took a step or were tried (0 when !has_pose)
  // Inliers in front of both cameras for the recoverPose estimate (0 when !has_pose).
  int pose_num_cheiral = 0;
};

class GeometricVerifier {
 public:
  // Throws InvalidArgumentError (options.Check()).
  explicit GeometricVerifier(const GeometricVerificationOptions& options = {});

  // Verifies that `match` (an earlier image) shows the same place as `query`. The direct indices
  // are used only by MatchingMethod::kDirectIndex and must come from the same vocabulary at the
  // same level. Throws InvalidArgumentError when a Features has keypoints.size() !=
  // descriptors.size(), when a FeatureVector used is malformed (offsets, order) or names a feature
  // index outside its Features, or when `intrinsics` is given but not valid(). Empty Features are
  // not an error: the result is kTooFewMatches. Thread-safe: a const method on immutable state;
  // the result depends only on the arguments and options (seed), not on other threads.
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
