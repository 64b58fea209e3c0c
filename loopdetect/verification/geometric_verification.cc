#include "loopdetect/geometric_verification.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "loopdetect/core/names.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/errors.h"
#include "loopdetect/verification/epipolar.h"
#include "loopdetect/verification/matching.h"

namespace loopdetect {

std::string ToString(MatchingMethod method) {
  switch (method) {
    case MatchingMethod::kDirectIndex: return "direct_index";
    case MatchingMethod::kExhaustive: return "exhaustive";
    case MatchingMethod::kNone: return "none";
  }
  return "unknown";
}

MatchingMethod ParseMatchingMethod(const std::string& name) {
  const std::string n = internal::CanonicalName(name);
  if (n == "direct_index") return MatchingMethod::kDirectIndex;
  if (n == "exhaustive") return MatchingMethod::kExhaustive;
  if (n == "none") return MatchingMethod::kNone;
  throw InvalidArgumentError("unknown matching method '" + name + "' (valid: direct_index, exhaustive, none)");
}

std::string ToString(VerificationStatus status) {
  switch (status) {
    case VerificationStatus::kOk: return "ok";
    case VerificationStatus::kTooFewMatches: return "too_few_matches";
    case VerificationStatus::kTooFewInliers: return "too_few_inliers";
    case VerificationStatus::kSkipped: return "skipped";
  }
  return "unknown";
}

void GeometricVerificationOptions::Check() const {
  std::string errors;
  if (method != MatchingMethod::kDirectIndex && method != MatchingMethod::kExhaustive && method != MatchingMethod::kNone)
    errors += " method is not a MatchingMethod value;";
  if (max_hamming < 0 || max_hamming > Descriptor256::kBits)
    errors += " max_hamming must be in 0..256 bits (got " + std::to_string(max_hamming) + ");";
  if (!(ratio > 0.0 && ratio <= 1.0)) errors += " ratio must be in (0, 1] (got " + std::to_string(ratio) + ");";
  if (!(ransac_threshold_px > 0.0) || !std::isfinite(ransac_threshold_px))
    errors += " ransac_threshold_px must be > 0 pixels (got " + std::to_string(ransac_threshold_px) + ");";
  if (!(ransac_confidence > 0.0 && ransac_confidence < 1.0))
    errors += " ransac_confidence must be in (0, 1) (got " + std::to_string(ransac_confidence) + ");";
  if (ransac_max_iterations < 1)
    errors += " ransac_max_iterations must be >= 1 (got " + std::to_string(ransac_max_iterations) + ");";
  if (min_inliers < 8) errors += " min_inliers must be >= 8 (got " + std::to_string(min_inliers) + ");";
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0))
    errors += " min_inlier_ratio must be in [0, 1] (got " + std::to_string(min_inlier_ratio) + ");";
  if (ceres_max_iterations < 0)
    errors += " ceres_max_iterations must be >= 0 (got " + std::to_string(ceres_max_iterations) + ");";
  if (pose_essential_ransacs < 0 || pose_essential_ransacs > 64)
    errors += " pose_essential_ransacs must be in 0..64 (got " + std::to_string(pose_essential_ransacs) + ");";
  if (num_threads < 0) errors += " num_threads must be >= 0 (got " + std::to_string(num_threads) + ");";
  if (!(pose_loss_scale_px > 0.0) || !std::isfinite(pose_loss_scale_px))
    errors += " pose_loss_scale_px must be > 0 pixels (got " + std::to_string(pose_loss_scale_px) + ");";
  if (!errors.empty()) throw InvalidArgumentError("invalid geometric verification options:" + errors);
}

GeometricVerifier::GeometricVerifier(const GeometricVerificationOptions& options) : options_(options) {
  options_.Check();
}

namespace {

void ValidateInputs(const GeometricVerificationOptions& options, const Features& query,
                    const FeatureVector& query_direct_index, const Features& match,
                    const FeatureVector& match_direct_index) {
  internal::ValidateFeatures(query, "query features");
  internal::ValidateFeatures(match, "match features");
  if (options.method == MatchingMethod::kDirectIndex) {
    internal::ValidateFeatureVector(query_direct_index, query.size(), "query direct index");
    internal::ValidateFeatureVector(match_direct_index, match.size(), "match direct index");
  }
}

}  // namespace

std::vector<FeatureMatch> GeometricVerifier::Match(const Features& query, const FeatureVector& query_direct_index,
                                                   const Features& match,
                                                   const FeatureVector& match_direct_index) const {
  if (options_.method == MatchingMethod::kNone) return {};
  ValidateInputs(options_, query, query_direct_index, match, match_direct_index);
  return internal::MatchFeatures(options_, query, query_direct_index, match, match_direct_index);
}

GeometricVerificationResult GeometricVerifier::Verify(const Features& query, const FeatureVector& query_direct_index,
                                                      const Features& match, const FeatureVector& match_direct_index,
                                                      const std::optional<CameraIntrinsics>& intrinsics) const {
  GeometricVerificationResult result;
  if (options_.method == MatchingMethod::kNone) {
    result.verified = true;
    result.status = VerificationStatus::kSkipped;
    result.num_matches = -1;
    result.num_inliers = -1;
    return result;
  }
  ValidateInputs(options_, query, query_direct_index, match, match_direct_index);
  if (intrinsics && !intrinsics->valid())
    throw InvalidArgumentError("camera intrinsics must have fx > 0 and fy > 0 (got fx = " +
                               std::to_string(intrinsics->fx) + ", fy = " + std::to_string(intrinsics->fy) + ")");

  const std::vector<FeatureMatch> matches =
      internal::MatchFeatures(options_, query, query_direct_index, match, match_direct_index);
  result.num_matches = static_cast<int>(matches.size());
  constexpr std::size_t kMinMatchesForF = 8;
  if (matches.size() < kMinMatchesForF) {
    result.status = VerificationStatus::kTooFewMatches;
    return result;
  }

  std::vector<Eigen::Vector2d> points1, points2;
  points1.reserve(matches.size());
  points2.reserve(matches.size());
  for (const FeatureMatch& m : matches) {
    const Keypoint& a = query.keypoints[m.query_index];
    const Keypoint& b = match.keypoints[m.match_index];
    points1.emplace_back(a.x, a.y);
    points2.emplace_back(b.x, b.y);
  }
  internal::FundamentalRansacOptions ransac;
  ransac.threshold_px = options_.ransac_threshold_px;
  ransac.confidence = options_.ransac_confidence;
  ransac.max_iterations = options_.ransac_max_iterations;
  ransac.seed = options_.seed;
  const internal::FundamentalEstimate fundamental = internal::EstimateFundamentalRansac(points1, points2, ransac);
  result.status = VerificationStatus::kTooFewInliers;
  if (!fundamental.found) return result;

  result.fundamental = fundamental.F;
  std::vector<Eigen::Vector2d> inliers1, inliers2;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (!fundamental.inlier[i]) continue;
    result.inliers.push_back(matches[i]);
    inliers1.push_back(points1[i]);
    inliers2.push_back(points2[i]);
  }
  result.num_inliers = static_cast<int>(result.inliers.size());
  if (result.num_inliers < options_.min_inliers) return result;
  if (static_cast<double>(result.num_inliers) < options_.min_inlier_ratio * static_cast<double>(result.num_matches))
    return result;
  result.verified = true;
  result.status = VerificationStatus::kOk;

  if (!intrinsics || !options_.estimate_pose) return result;
  // Refine every starting pose and keep the lowest final cost (the first on ties).
  const int threads = internal::ResolveThreads(options_.num_threads);
  const std::vector<internal::RelativePose> starts = internal::InitialPoses(
      fundamental.F, *intrinsics, inliers1, inliers2, ransac, options_.pose_essential_ransacs, threads);
  if (starts.empty()) return result;
  internal::PoseRefinementOptions refinement;
  refinement.max_iterations = options_.ceres_max_iterations;
  refinement.loss_scale_px = options_.pose_loss_scale_px;
  std::vector<internal::RelativePose> refined(starts);
  std::vector<internal::PoseRefinementSummary> summaries(starts.size());
  internal::ParallelForChunks(starts.size(), threads, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      summaries[i] = internal::RefinePose(*intrinsics, inliers1, inliers2, refinement, &refined[i]);
  });
  std::size_t best = 0;
  for (std::size_t i = 1; i < starts.size(); ++i)
    if (summaries[i].final_cost < summaries[best].final_cost) best = i;
  internal::RelativePose pose = refined[best];
  const internal::PoseRefinementSummary summary = summaries[best];
  if (!internal::DisambiguatePose(*intrinsics, inliers1, inliers2, &pose)) return result;

  result.has_pose = true;
  result.rotation = pose.rotation;
  result.translation = pose.translation;
  result.essential = internal::Skew(pose.translation) * pose.rotation;
  result.pose_initial_cost = summary.initial_cost;
  result.pose_final_cost = summary.final_cost;
  result.pose_iterations = summary.iterations;
  result.pose_num_cheiral = pose.num_cheiral;
  internal::PoseCovariance covariance;
  if (internal::EstimatePoseCovariance(*intrinsics, inliers1, inliers2, options_.pose_loss_scale_px, pose, &covariance)) {
    result.has_pose_covariance = true;
    result.pose_covariance = covariance.covariance;
    result.translation_basis = covariance.translation_basis;
    result.pose_sigma_px = covariance.sigma_px;
  }
  return result;
}

}  // namespace loopdetect
