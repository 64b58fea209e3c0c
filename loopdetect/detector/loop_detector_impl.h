// Internal state of LoopDetector, shared by the processing code and the checkpoint code.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <tuple>
#include <optional>
#include <utility>
#include <shared_mutex>
#include <unordered_map>
#include <vector>

#include "loopdetect/loop_detector.h"
#include "loopdetect/detector/path_localisation.h"
#include "loopdetect/detector/replay_cache.h"
#include "loopdetect/verification/absolute_pose.h"

namespace loopdetect {

// The verification options of the pose walk's steps: the detector's, with its own pose starts.
inline GeometricVerificationOptions WalkVerificationOptions(const LoopDetectorOptions& o) {
  GeometricVerificationOptions walk = o.verification;
  if (o.pose_walk_essential_ransacs >= 0) walk.pose_essential_ransacs = o.pose_walk_essential_ransacs;
  return walk;
}

namespace internal {
// The vocabulary-tree index of a detector made from a vocabulary (checks the options first).
std::unique_ptr<PlaceIndex> MakeTreeIndex(std::shared_ptr<const Vocabulary> vocabulary, const LoopDetectorOptions& options);

// A pose Process() accepts and a checkpoint may hold: finite, with a unit quaternion.
inline bool IsValidOdometryPose(const OdometryPose& pose) {
  return pose.centre.allFinite() && pose.rotation.coeffs().allFinite() && std::abs(pose.rotation.norm() - 1.0) < 1e-6;
}

// Median image distance between the two keypoints of each inlier of `v`, pixels (-1 without
// inliers); with a pose and intrinsics, after removing the rotation.
double MedianInlierFlow(const GeometricVerificationResult& v, const Features& query, const Features& match,
                        const std::optional<CameraIntrinsics>& intrinsics);
}  // namespace internal

// What a verification estimates besides the fundamental matrix.
enum class PoseMode {
  kNone,      // no pose
  kWalkStep,  // the pose walk's cheaper pose (WalkVerificationOptions)
  kFull,      // the pose of the verification options, as reported
};

struct LoopDetector::Impl {
  Impl(std::unique_ptr<PlaceIndex> place_index, const LoopDetectorOptions& o, const FeatureExtractorOptions& fo,
       std::optional<CameraIntrinsics> k)
      : options((o.Check(), o)),
        extractor(fo),
        index(std::move(place_index)),
        verifier(o.verification),
        walk_verifier(WalkVerificationOptions(o)),
        window(o.max_distance_between_groups, o.max_distance_between_queries),
        intrinsics(k) {}

  // Last frame id a query at `timestamp` may match (-1: none).
  std::int64_t LastEligibleFrame(FrameId query, double timestamp) const {
    if (options.dislocal_frames >= 0) return static_cast<std::int64_t>(query) - options.dislocal_frames - 1;
    // timestamps ascend: binary search for the last frame strictly older than dislocal.
    auto it = std::lower_bound(timestamps.begin(), timestamps.end(), timestamp - options.dislocal_s);
    return static_cast<std::int64_t>(it - timestamps.begin()) - 1;
  }

  // The decision chain for a frame being queried (r->query, r->timestamp_s set), against the
  // database as it is; `window` is the temporal window it updates.
  void Detect(const IndexedFrame& frame, const Features& features, TemporalWindow* window, DetectionResult* r);
  // Checks a frame about to be added or queried (odometry, features, timestamp order).
  void CheckFrame(const Features& features, double timestamp_s, const std::optional<OdometryPose>& odometry) const;
  // Appends a described frame (index, features, time, odometry, keyframe id, result).
  void Append(IndexedFrame frame, Features features, double timestamp_s, const std::optional<OdometryPose>& odometry,
              KeyframeId id, const DetectionResult& r, std::optional<std::pair<std::size_t, DetectionStatus>> resolved);
  // The id a new frame gets (its number when `id` is empty); InvalidArgumentError when taken.
  KeyframeId NewKeyframeId(std::optional<KeyframeId> id) const;
  DetectionResult ProcessFrame(std::optional<KeyframeId> id, Features features, double timestamp_s,
                               const std::optional<OdometryPose>& odometry, double features_ms);
  void VerifyIsland(const Island& island, const IndexedFrame& frame, const Features& features, double factor, DetectionResult* r);

  // Verification of the frame being processed against an earlier one, through the replay cache
  // when one is set.
  GeometricVerificationResult VerifyAgainst(const Features& features, const FeatureVector& fv, FrameId candidate,
                                            PoseMode mode) const;
  std::vector<QueryResult> CachedQuery(const IndexedFrame& frame, std::int64_t last) const;
  IndexedFrame CachedDescribe(const Features& features) const;

  // +1: the old camera of `v` is behind the query camera, -1: ahead, 0: neither (beside, or no pose).
  int WalkSide(const GeometricVerificationResult& v) const;
  // True when `v` tells no side (pose_walk_confirm_side: no pose, or implausible).
  bool ReadsNoSide(const GeometricVerificationResult& v) const;
  // The pose walk (LoopDetectorOptions::pose_walk_steps, detector/pose_walk.cc) from the verified
  // candidate r->candidate, whose verification (with pose) is r->verification; moves the match to
  // the old frame that passed the query. Returns false when the loop is rejected.
  bool PoseWalk(const IndexedFrame& query, const Features& features, DetectionResult* r) const;
  class PoseWalker;

  // DetectorMode::kLocalise (detector/localise.cc): from the verified candidate r->candidate with
  // its full pose in r->verification, localises the query on the old path, moves the match to the
  // nearest old frame and sets r->status (kLoop, kNotLocalised or kTooFar).
  void Localise(const IndexedFrame& query, const Features& features, DetectionResult* r) const;
  // With odometry at the candidate: the query's absolute pose against the points the candidate
  // shares with the other old `frames` (triangulated with their odometry poses), in the
  // odometry's frame: the consensus pose's centre decides (the returned position); its weighted
  // refinement and covariance (AbsolutePose::weighted_pose, covariance) go to `metric_pose` and
  // `metric_covariance` when localised.
  internal::RayIntersection LocaliseByStructure(const IndexedFrame& query, const Features& features,
                                                const std::vector<std::int64_t>& frames, DetectionResult* r,
                                                internal::CameraPose* metric_pose,
                                                internal::PoseCovariance* metric_covariance) const;
  // Without odometry, the old frame localisation_step_frames from f in `direction`, within
  // [0, last].
  std::int64_t FrameStep(std::int64_t f, int direction, std::int64_t last) const;
  // Without odometry: the rays from the old `frames` (and the frames further on while they all see
  // the query ahead or behind) to the query, in the candidate camera's frame flattened by `flat`;
  // fills `path` with the old frames' centres in that frame when localised.
  internal::RayIntersection LocaliseByRays(const IndexedFrame& query, const Features& features,
                                           const std::vector<std::int64_t>& frames,
                                           const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& flat,
                                           DetectionResult* r, std::vector<std::pair<std::int64_t, Eigen::Vector3d>>* path) const;
  // Verification of old frame b against old frame a (X_b = R X_a + s t), with the pose or not,
  // memoised: the same old pairs recur for consecutive queries of a loop segment.
  const GeometricVerificationResult& VerifyOldPair(FrameId a, FrameId b, bool pose) const;

  LoopDetectorOptions options;
  FeatureExtractor extractor;
  std::unique_ptr<PlaceIndex> index;
  GeometricVerifier verifier;
  GeometricVerifier walk_verifier;
  TemporalWindow window;
  std::optional<CameraIntrinsics> intrinsics;
  std::vector<Features> frame_features;
  std::vector<double> timestamps;
  std::vector<std::optional<OdometryPose>> odometry;  // per frame, as given to Process
  std::vector<KeyframeId> keyframe_ids;              // per frame, the caller's id
  std::unordered_map<KeyframeId, FrameId> frame_of_keyframe;
  IndexedFrame last;  // the previous frame as described (DLoopDetector's normalisation)
  // VerifyOldPair's memo (a cache of a deterministic function: not part of the checkpoint).
  mutable std::map<std::tuple<FrameId, FrameId, bool>, GeometricVerificationResult> old_pairs;

  mutable std::shared_mutex results_mutex;
  std::vector<DetectionResult> results;
  std::shared_ptr<ReplayCache> replay;
  std::string verification_key;  // verification options + index description (replay cache keys)
  std::string walk_verification_key;
  std::string index_key;  // the index's Description()
  std::size_t num_loops = 0;
  std::size_t num_postings = 0;
};

}  // namespace loopdetect
