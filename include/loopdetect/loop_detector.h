// The online loop detector (DLoopDetector semantics by default, with opt-in improvements).
//
// Thread safety: Process(), ProcessKeyframe(), AddKeyframe(), Query() and Save() must be called
// from one thread at a time (the SLAM front end's or loop-closing thread's). While one of them
// runs, any number of other threads may call num_frames(), result(), loops(), stats(),
// keyframe_id() and FrameOfKeyframe(): they read a snapshot guarded by a shared mutex and never
// see a half-written frame. Everything else (index(), features()) is for the processing thread
// only.
// Besides OpenCV's own thread pool (which Process(image) uses through ORB extraction), Process()
// starts threads only with verification.num_threads != 1 (for the pose work of a verification,
// joined before the verification returns).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <shared_mutex>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "loopdetect/camera.h"
#include "loopdetect/database.h"
#include "loopdetect/place_index.h"
#include "loopdetect/features.h"
#include "loopdetect/geometric_verification.h"
#include "loopdetect/islands.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {

enum class DetectionStatus {
  kLoop,                    // verified loop: match is set
  kCloseMatchesOnly,        // every frame in the database is within dislocal of the query
  kNoDatabaseResults,       // no older frame shares a word with the query
  kLowExpectedScore,        // score against the previous frame below min_nss_factor
  kLowScores,               // no result with normalised score >= alpha
  kNoIsland,                // no island long enough
  kNoTemporalConsistency,   // fewer than k consistent previous queries
  kFailedGeometry,          // verification rejected every candidate
  // With confirm_window > 0 only: verified, but not reported until the next frame confirms it
  // (match is set); the next Process() turns it into kLoop or kUnconfirmed.
  kPendingConfirmation,
  kUnconfirmed,             // verified, but the next frame did not verify a match near it
  kNoFeatures,              // the frame has no features (a blank or featureless image): not queried
  // DetectorMode::kLocalise only (match and candidate are the nearest old frame):
  kNotLocalised,            // verified, but fewer than two old views agree on where the query is
  kTooFar,                  // localised farther than max_loop_distance_m from the old frame (odometry scale)
  kNotQueried,              // added with AddKeyframe(): in the database, never queried
};
const char* ToString(DetectionStatus status);  // "loop", "close_matches_only", ...

// The two behaviours users can name.
enum class DetectorMode {
  // DLoopDetector's decision chain (islands, temporal consistency, one verification).
  kDLoopDetector,
  // The same chain up to the verified candidate, then: where is the query on the old path? With
  // odometry (locally metric) the points the candidate shares with its neighbours are
  // triangulated with their odometry poses and the query's absolute pose against them puts it in
  // metres; a loop farther than max_loop_distance_m from the nearest old frame is rejected.
  // Without odometry the candidate and old frames around it are verified with the pose and their
  // rays to the query camera meet at its position (path_localisation.h). The match becomes the
  // old frame nearest to it.
  kLocalise,
};
DetectorMode ParseDetectorMode(const std::string& name);  // "dloopdetector", "localise"
const char* ToString(DetectorMode mode);

// Camera pose from the system's odometry (wheel, IMU or visual): drifting over a sequence but
// locally metric, which is all the localisation uses (old frames next to each other).
struct OdometryPose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // camera-to-world
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();               // camera centre in the odometry frame, metres
};


struct LoopDetectorOptions {
  DetectorMode mode = DetectorMode::kDLoopDetector;
  // kLocalise with odometry: a loop whose query is localised farther than this from the nearest
  // old frame is rejected (kTooFar), metres. Also the spacing of the old frames verified around
  // the candidate: about half of it before and after, so that they bracket a query within it.
  double max_loop_distance_m = 4.0;
  // kLocalise without odometry: the old frames verified around the candidate are this many frames
  // before and after it (the old path's own spacing is the unit of the localisation).
  int localisation_step_frames = 3;
  // kLocalise without odometry: an old view agrees with a position when its bearing points within this angle of it,
  // degrees (the five-point pose's direction is good to 1-2 degrees; a bas-relief misreading is
  // off by tens).
  double localisation_max_ray_error_deg = 5.0;
  // Direct-index level for verification, counted up from the leaves (DLoopDetector: 2 on L=6;
  // 0 matches only features of the same word: fast, fewer matches).
  int direct_index_levels_up = 2;
  // Database results kept per query before thresholds (DLoopDetector: 50).
  int max_db_results = 50;
  // Normalise scores by the score of the query against the previous frame ("expected score").
  bool use_nss = true;
  // Skip the frame when the expected score is below this (it is then uninformative).
  double min_nss_factor = 0.005;
  // Minimum normalised score of a database result. Lower: more candidates, more verification.
  double alpha = 0.3;
  // Frames closer in time than this to the query are never candidates, seconds.
  double dislocal_s = 2.0;
  // When >= 0, exclude the last `dislocal_frames` frames instead (sequences without times).
  int dislocal_frames = -1;
  IslandOptions islands;
  // Consecutive consistent queries required before verification: entries > k (DLoopDetector: 3).
  int k = 3;
  // Islands of consecutive queries are consistent when within this many frames (DLoopDetector: 3).
  int max_distance_between_groups = 3;
  // Queries further apart than this many frames restart the window (DLoopDetector: 2).
  int max_distance_between_queries = 2;
  GeometricVerificationOptions verification;
  // Improvement (1 = DLoopDetector: verify only the island's best-scoring frame). With N > 1 the
  // N best-scoring frames of the island are verified and the one with most inliers is the match:
  // it is the geometrically closest view, which turns "right street, frame 4-10 m away" into the
  // right frame, at the cost of up to N verifications per candidate loop.
  int verify_candidates = 1;
  // Improvement (0 = off, DLoopDetector has nothing like it; needs intrinsics and
  // verification.estimate_pose). Pose walk: a forward camera matches the right street from metres
  // behind (or ahead of) the nearest old frame, and the relative pose says which: the match
  // camera's centre in the query camera's frame, c = -R^T t, points backwards (c_z < -cos) or
  // forwards (c_z > cos). Then the frames after (before) the match along the old path are
  // verified one by one, with the pose, up to `pose_walk_steps` frames, and the first one that is
  // no longer behind (ahead) becomes the match: the old camera passes the query there. When the
  // walk cannot get there (a frame fails verification, the eligible frames or the steps run out)
  // the old path does not pass the query (the car left it) and the loop is rejected.
  int pose_walk_steps = 0;
  // The cosine of the cone around the optical axis (backwards / forwards) that counts as
  // "behind" / "ahead", in (0, 1].
  double pose_walk_cos = 0.7;
  // Reject the loop when the walk does not reach the crossing (else keep the first match).
  bool pose_walk_reject = true;
  // Confirm each side the walk reads by the next old frame. A narrow field of view lets the
  // five-point pose mistake a yaw rotation for a sideways translation (the bas-relief ambiguity):
  // the pose then reads "beside" while the old camera is still metres behind, and the walk stopped
  // there as if the old path passed the query. When the old frame after a crossing (after a
  // "beside" first match, the next or the previous one) still reads the starting side, the reading
  // was wrong and the walk goes on; a verified frame without a pose, or with one that puts the old
  // camera more than 30 degrees above or below the query (both ride on the road), reads no side
  // at all. Costs one verification per crossing and per reading it overturns, and up to two for a
  // first match that reads "beside"; they count against pose_walk_steps. On the KITTI 00 render,
  // where the car turns off the old street at frame 1636, this removed all 16 false loops (5-18 m).
  bool pose_walk_confirm_side = false;
  // After the crossing, walk on while the old camera reads "beside" and take the frame where it is
  // most nearly straight to the side of the query (where the old path passes it). Without this
  // the walk stops at the edge of the cone (pose_walk_cos): on two parallel lines 3.5 m apart,
  // still 3-4 m before the passing point. Its frames count against pose_walk_steps. A first match
  // that already reads "beside" is kept as it is (no walk, no refinement).
  bool pose_walk_refine_crossing = false;
  // Five-point RANSAC starts of the pose estimated at each step of the walk (the walk only needs
  // the side the old camera is on, not a pose for a SLAM back end), 0..64; -1 = the same as
  // verification.pose_essential_ransacs. The frame the walk ends on is verified again with the
  // full verification options, so the reported pose is the same quality either way. Each start
  // costs a five-point RANSAC and one Ceres refinement, the walk's main cost: on the KITTI 05
  // render, 1 (2 starts instead of 4) took the pipelined run from 1.23-1.30x to 1.04-1.05x the
  // ORB extraction time with the same loops; 0 (one start) lost 2 of 381 true loops.
  int pose_walk_essential_ransacs = -1;
  // Improvement (0 = off, DLoopDetector has nothing like it). Geometric temporal consistency,
  // delayed by one frame: a verified loop of frame i is only reported once frame i+1 is verified
  // too (after its pose walk) with a match within `confirm_window` frames of frame i's. Where the
  // car leaves the old path, or at a crossing seen from metres away, the verification succeeds
  // on isolated frames only, with matches that jump around. Frame i's result is
  // kPendingConfirmation until frame i+1 has been processed, then kLoop (counted, in loops()) or
  // kUnconfirmed; Process(i+1) reports it in DetectionResult::confirmed_frame. The last frame of
  // a sequence stays pending.
  int confirm_window = 0;

  void Check() const;  // InvalidArgumentError listing every bad field
};

struct StageTimes {
  double features_ms = 0.0;      // ORB extraction (0 when features were given)
  double transform_ms = 0.0;     // bag of words + direct index
  double query_ms = 0.0;         // database query
  double islands_ms = 0.0;       // thresholds, islands and temporal consistency
  double verification_ms = 0.0;  // geometric verification (all candidates)
  double total_ms = 0.0;
};

// The id a SLAM system gives its keyframes (any value >= 0, unique within a detector).
using KeyframeId = std::int64_t;

// Frame numbers (query, match, candidate, island_*, confirmed_frame) count the frames in the
// order they entered the detector, from 0; query_id / match_id are the caller's keyframe ids of
// query and match (equal to the frame numbers for frames given without an id).
struct DetectionResult {
  DetectionStatus status = DetectionStatus::kCloseMatchesOnly;
  FrameId query = 0;            // for Query(): the number the frame would get if it were added
  KeyframeId query_id = -1;     // the caller's id of the query (-1 for Query(): not added)
  double timestamp_s = 0.0;
  std::int64_t match = -1;      // the matched frame when status == kLoop, else -1
  KeyframeId match_id = -1;     // the caller's id of match (-1 when match is -1)
  std::int64_t candidate = -1;  // best candidate considered (island best / verified), -1 if none
  double score = 0.0;           // raw score of the candidate
  double expected_score = 0.0;  // score of the query against the previous frame
  double nss = 0.0;             // score / expected_score (or score when use_nss is off)
  std::int64_t island_first = -1;
  std::int64_t island_last = -1;
  double island_score = 0.0;
  int consistent_entries = 0;
  int num_features = 0;
  int candidates_verified = 0;
  std::int64_t confirmed_frame = -1;  // confirm_window: the previous frame, if this one confirmed it
  double inlier_flow_px = -1.0;  // median image motion of the inliers, pixels (-1: not verified)
  // kLocalise: the localisation of the query on the old path (distance and offset are metres with
  // odometry, old-frame steps (localisation_step_frames = 1) without; -1 when not localised).
  // Old views that localise the query: without odometry, those whose rays agree on its position;
  // with odometry, the old frames whose triangulated points its absolute pose explains.
  int localisation_views = 0;
  bool localisation_metric = false;    // distances in metres (odometry) rather than old-frame steps
  double loop_distance = -1.0;         // from the query to the match (the nearest old frame)
  double path_offset = -1.0;           // from the query to the old path (lateral offset beside it)
  // kLocalise with odometry, once localised: the query camera relative to `candidate` (the match
  // of a kLoop) with metric scale, X_candidate = metric_rotation * X_query + metric_translation
  // (metres), from the query's absolute pose against the old frames' triangulated points (its
  // weighted refinement given the points' uncertainty; loop_distance and the status come from the
  // consensus pose before it) and the candidate's odometry pose: the loop constraint of a back end that knows scale. False without
  // odometry and in the other modes (the verification's pose has a unit translation).
  bool has_metric_pose = false;
  Eigen::Matrix3d metric_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d metric_translation = Eigen::Vector3d::Zero();
  // Its first-order covariance, 6x6 in this order: the rotation (radians, a perturbation on the
  // right, metric_rotation * Exp(d): in the query camera's axes), then metric_translation (metres,
  // in the candidate camera's axes); what a back end's loop edge weighs the constraint with. From
  // the pixel noise the absolute pose's residuals show and the triangulated points' own
  // uncertainty; it leaves out the odometry's error between the old frames (README, "Localising
  // the query on the old path"). Zero when !has_metric_pose.
  Eigen::Matrix<double, 6, 6> metric_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  GeometricVerificationResult verification;  // of the candidate; default when not verified
  StageTimes times;
};

struct DetectorStats {
  std::size_t frames = 0;
  std::size_t loops = 0;
  std::size_t postings = 0;
};

struct CheckpointOptions {
  // Keep every frame's features in the file (self-contained). Off: only a hash of each frame's
  // features; Load() then needs a FeatureSource that gives them again (the SLAM system's own
  // store, a feature cache, or extraction from the images with the same options: ORB extraction
  // is deterministic), and refuses features that differ from the saved hash. Features are most
  // of a checkpoint (3.6x smaller without them on the demo).
  bool store_features = true;
};

// The features of frame `frame` (0-based, the detector's frame numbers), for Load() of a
// checkpoint saved without them.
using FeatureSource = std::function<Features(FrameId frame)>;

// Memo for replaying the same frames with many decision settings (loopdetect sweep); see
// UseReplayCache(). Opaque outside the library.
class ReplayCache;
std::shared_ptr<ReplayCache> MakeReplayCache();
struct ReplayCacheStats {
  std::size_t verifications = 0;  // geometric verifications computed
  std::size_t reused = 0;         // verifications answered from the cache
};
ReplayCacheStats GetReplayCacheStats(ReplayCache& cache);

class LoopDetector {
 public:
  // On the vocabulary tree (the Database of `vocabulary`, direct index at
  // options.direct_index_levels_up).
  LoopDetector(std::shared_ptr<const Vocabulary> vocabulary, const LoopDetectorOptions& options,
               const FeatureExtractorOptions& feature_options = {}, std::optional<CameraIntrinsics> intrinsics = std::nullopt);
  // On any place index (empty; the detector owns it from here on).
  LoopDetector(std::unique_ptr<PlaceIndex> index, const LoopDetectorOptions& options,
               const FeatureExtractorOptions& feature_options = {}, std::optional<CameraIntrinsics> intrinsics = std::nullopt);
  ~LoopDetector();
  LoopDetector(LoopDetector&&) noexcept;
  LoopDetector& operator=(LoopDetector&&) noexcept;

  // Extracts ORB features and processes them (query, then add). Timestamps must not decrease.
  // The frame's keyframe id is its frame number (InvalidArgumentError when a keyframe already
  // has that id).
  DetectionResult Process(const cv::Mat& image, double timestamp_s, const std::optional<OdometryPose>& odometry = std::nullopt);
  // Processes already extracted features (e.g. from the SLAM front end, or extracted on another
  // thread: see `loopdetect run`, which extracts frame t+1 while frame t is processed).
  DetectionResult Process(Features features, double timestamp_s, double features_ms = 0.0);
  // ... with the frame's odometry pose (kLocalise uses it for metric scale; frames without one
  // are localised without scale).
  DetectionResult Process(Features features, double timestamp_s, const std::optional<OdometryPose>& odometry,
                          double features_ms = 0.0);

  // The embedding API for a SLAM system that adds keyframes, not every frame (see
  // opencv_adapters.h for cv::KeyPoint + descriptor cv::Mat input). Ids are the caller's (>= 0,
  // unique: InvalidArgumentError otherwise); results name the match by its id as well.
  // Temporal consistency (k) and confirm_window count queried keyframes: a keyframe added without
  // a query is not a step of either.
  //
  // Query, then add: exactly Process() with the caller's id.
  DetectionResult ProcessKeyframe(KeyframeId id, Features features, double timestamp_s,
                                  const std::optional<OdometryPose>& odometry = std::nullopt);
  // Add without querying (e.g. keyframes of a map loaded from elsewhere, or a system that queries
  // only some keyframes); its result is kNotQueried.
  void AddKeyframe(KeyframeId id, Features features, double timestamp_s,
                   const std::optional<OdometryPose>& odometry = std::nullopt);
  // Query without adding (e.g. relocalisation of a frame that will not become a keyframe): the
  // decision Process() would take for this frame now, with the temporal window as it is, but
  // nothing of the detector changes (database, window, results). confirm_window does not apply:
  // there is no next frame to confirm it, so a verified loop is kLoop. Timestamps must not be
  // before the last added frame's. The replay cache is not used.
  DetectionResult Query(const Features& features, double timestamp_s,
                        const std::optional<OdometryPose>& odometry = std::nullopt) const;
  // The frame number of keyframe `id`, -1 when no keyframe has it; the keyframe id of `frame`
  // (std::out_of_range for an unknown frame). Readable from any thread.
  std::int64_t FrameOfKeyframe(KeyframeId id) const;
  KeyframeId keyframe_id(FrameId frame) const;

  // Readable from any thread (see the header comment).
  std::size_t num_frames() const;
  DetectionResult result(FrameId frame) const;  // std::out_of_range for an unknown frame
  std::vector<DetectionResult> loops() const;
  DetectorStats stats() const;

  // Checkpoint: index, features, keyframe ids, temporal window, results, and the options that
  // made it. Loading and continuing gives exactly the results of a run that never stopped.
  // Atomic write. Load refuses a checkpoint made by another index (method, parameters or
  // vocabulary) or with other decision options (detector, verification, feature extraction,
  // intrinsics; not verification.num_threads): FormatError naming the file, the fields and both
  // values. SavedOptions() reads them back, as "key=value" lines (the YAML keys of the config).
  void Save(const std::string& path, const CheckpointOptions& checkpoint = {}) const;
  // `features` is needed for a checkpoint saved without features (FormatError otherwise) and
  // ignored for one with them.
  static LoopDetector Load(const std::string& path, std::shared_ptr<const Vocabulary> vocabulary,
                           const LoopDetectorOptions& options, const FeatureExtractorOptions& feature_options = {},
                           std::optional<CameraIntrinsics> intrinsics = std::nullopt, const FeatureSource& features = nullptr);
  // ... into `index` (empty, made with the options of the saved one).
  static LoopDetector Load(const std::string& path, std::unique_ptr<PlaceIndex> index, const LoopDetectorOptions& options,
                           const FeatureExtractorOptions& feature_options = {},
                           std::optional<CameraIntrinsics> intrinsics = std::nullopt, const FeatureSource& features = nullptr);
  // True when the checkpoint at `path` holds its frames' features (FormatError / IoError for a
  // file that is no checkpoint).
  static bool CheckpointHasFeatures(const std::string& path);

  static std::vector<std::pair<std::string, std::string>> SavedOptions(const std::string& path);

  // Shares bags of words, query results and verifications with other detectors that process
  // the same frames in the same order (only the decision settings differ). Decisions are exactly
  // those taken without the cache; it only saves time. Detectors on different threads may share
  // one cache.
  void UseReplayCache(std::shared_ptr<ReplayCache> cache);

  const LoopDetectorOptions& options() const;
  const PlaceIndex& index() const;
  const Features& features(FrameId frame) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace loopdetect
