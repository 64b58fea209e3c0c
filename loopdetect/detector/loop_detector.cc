#include "loopdetect/loop_detector.h"

#include <algorithm>
#include <functional>
#include <chrono>
#include <sstream>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <stdexcept>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "loopdetect/detector/loop_detector_impl.h"
#include "loopdetect/detector/options_record.h"
#include "loopdetect/verification/matching.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary_tree_index.h"

namespace loopdetect {
namespace internal {

// Median image distance between the two keypoints of each inlier, pixels: close to 0 when the
// two views were taken from nearly the same pose, growing with the distance between them.
// With a pose, the rotation is removed first: what is left is the parallax due to translation.
double MedianInlierFlow(const GeometricVerificationResult& v, const Features& query, const Features& match,
                        const std::optional<CameraIntrinsics>& intrinsics) {
  if (v.inliers.empty()) return -1.0;
  std::vector<double> flow;
  flow.reserve(v.inliers.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();  // infinite homography query -> match
  if (v.has_pose && intrinsics) {
    Eigen::Matrix3d K;
    K << intrinsics->fx, 0, intrinsics->cx, 0, intrinsics->fy, intrinsics->cy, 0, 0, 1;
    H = K * v.rotation * K.inverse();
  }
  for (const FeatureMatch& m : v.inliers) {
    const Keypoint& a = query.keypoints[static_cast<std::size_t>(m.query_index)];
    const Keypoint& b = match.keypoints[static_cast<std::size_t>(m.match_index)];
    const Eigen::Vector3d p = H * Eigen::Vector3d(a.x, a.y, 1.0);
    flow.push_back(std::hypot(p.x() / p.z() - b.x, p.y() / p.z() - b.y));
  }
  std::nth_element(flow.begin(), flow.begin() + static_cast<std::ptrdiff_t>(flow.size() / 2), flow.end());
  return flow[flow.size() / 2];
}

}  // namespace internal

const char* ToString(DetectionStatus status) {
  switch (status) {
    case DetectionStatus::kLoop: return "loop";
    case DetectionStatus::kCloseMatchesOnly: return "close_matches_only";
    case DetectionStatus::kNoDatabaseResults: return "no_db_results";
    case DetectionStatus::kLowExpectedScore: return "low_expected_score";
    case DetectionStatus::kLowScores: return "low_scores";
    case DetectionStatus::kNoIsland: return "no_island";
    case DetectionStatus::kNoTemporalConsistency: return "no_temporal_consistency";
    case DetectionStatus::kFailedGeometry: return "failed_geometry";
    case DetectionStatus::kPendingConfirmation: return "pending_confirmation";
    case DetectionStatus::kUnconfirmed: return "unconfirmed";
    case DetectionStatus::kNoFeatures: return "no_features";
    case DetectionStatus::kNotLocalised: return "not_localised";
    case DetectionStatus::kTooFar: return "too_far";
    case DetectionStatus::kNotQueried: return "not_queried";
  }
  return "unknown";
}

DetectorMode ParseDetectorMode(const std::string& name) {
  if (name == "dloopdetector") return DetectorMode::kDLoopDetector;
  if (name == "localise") return DetectorMode::kLocalise;
  throw InvalidArgumentError("unknown detector mode '" + name + "' (expected dloopdetector or localise)");
}

const char* ToString(DetectorMode mode) { return mode == DetectorMode::kDLoopDetector ? "dloopdetector" : "localise"; }

void LoopDetectorOptions::Check() const {
  std::string errors;
  auto require = [&](bool ok, const std::string& what, auto value) {
    if (ok) return;
    std::ostringstream got;
    got << value;
    errors += " " + what + " (got " + got.str() + ");";
  };
  require(max_loop_distance_m > 0.0, "max_loop_distance_m must be > 0", max_loop_distance_m);
  require(localisation_step_frames >= 1, "localisation_step_frames must be >= 1", localisation_step_frames);
  require(localisation_max_ray_error_deg > 0.0 && localisation_max_ray_error_deg < 90.0,
          "localisation_max_ray_error_deg must be in (0, 90)", localisation_max_ray_error_deg);
  require(direct_index_levels_up >= 0, "direct_index_levels_up must be >= 0", direct_index_levels_up);
  require(max_db_results >= 1, "max_db_results must be >= 1", max_db_results);
  require(min_nss_factor >= 0.0, "min_nss_factor must be >= 0", min_nss_factor);
  require(alpha >= 0.0, "alpha must be >= 0", alpha);
  require(dislocal_s >= 0.0, "dislocal_s must be >= 0", dislocal_s);
  require(islands.max_intragroup_gap >= 1, "max_intragroup_gap must be >= 1", islands.max_intragroup_gap);
  require(islands.min_matches_per_group >= 1, "min_matches_per_group must be >= 1", islands.min_matches_per_group);
  require(k >= 0, "k must be >= 0", k);
  require(max_distance_between_groups >= 0, "max_distance_between_groups must be >= 0", max_distance_between_groups);
  require(max_distance_between_queries >= 1, "max_distance_between_queries must be >= 1", max_distance_between_queries);
  require(verify_candidates >= 1, "verify_candidates must be >= 1", verify_candidates);
  require(pose_walk_steps >= 0, "pose_walk_steps must be >= 0", pose_walk_steps);
  require(pose_walk_cos > 0.0 && pose_walk_cos <= 1.0, "pose_walk_cos must be in (0, 1]", pose_walk_cos);
  require(pose_walk_essential_ransacs >= -1 && pose_walk_essential_ransacs <= 64,
          "pose_walk_essential_ransacs must be in -1..64", pose_walk_essential_ransacs);
  require(confirm_window >= 0, "confirm_window must be >= 0", confirm_window);
  if (!errors.empty()) throw InvalidArgumentError("invalid detector options:" + errors);
  verification.Check();
}

void LoopDetector::Impl::Detect(const IndexedFrame& frame, const Features& features, TemporalWindow* window, DetectionResult* r) {
  if (features.empty()) {  // nothing to query with (it would find nothing): said as such
    r->status = DetectionStatus::kNoFeatures;
    return;
  }
  const FrameId query = r->query;
  const std::int64_t last = LastEligibleFrame(query, r->timestamp_s);
  if (last < 0) {
    r->status = DetectionStatus::kCloseMatchesOnly;
    return;
  }
  auto start = std::chrono::steady_clock::now();
  std::vector<QueryResult> matches = CachedQuery(frame, last);
  r->times.query_ms = internal::MillisecondsSince(start);
  if (matches.empty()) {
    r->status = DetectionStatus::kNoDatabaseResults;
    return;
  }
  start = std::chrono::steady_clock::now();
  auto stop = [&](DetectionStatus status) {
    r->status = status;
    r->times.islands_ms = internal::MillisecondsSince(start);
  };
  r->candidate = matches.front().frame;
  r->score = matches.front().score;
  r->nss = matches.front().score;
  double factor = 1.0;
  if (options.use_nss) {
    factor = index->Score(frame, this->last);
    r->expected_score = factor;
    if (factor < options.min_nss_factor) return stop(DetectionStatus::kLowExpectedScore);
    r->nss = r->score / factor;
  }
  // Normalised scores; results are sorted by score, so the survivors are a prefix.
  for (QueryResult& m : matches) m.score /= factor;
  matches.erase(std::find_if(matches.begin(), matches.end(), [&](const QueryResult& m) { return m.score < options.alpha; }),
                matches.end());
  if (matches.empty()) return stop(DetectionStatus::kLowScores);
  const std::vector<Island> islands = ComputeIslands(std::move(matches), options.islands);
  const Island* island = BestIsland(islands);
  if (!island) return stop(DetectionStatus::kNoIsland);
  r->island_first = island->first;
  r->island_last = island->last;
  r->island_score = island->score;
  r->candidate = island->best_frame;
  r->nss = island->best_score;
  r->score = island->best_score * factor;
  r->consistent_entries = window->Update(*island, query);
  if (r->consistent_entries <= options.k) return stop(DetectionStatus::kNoTemporalConsistency);
  r->times.islands_ms = internal::MillisecondsSince(start);
  start = std::chrono::steady_clock::now();
  VerifyIsland(*island, frame, features, factor, r);
  r->times.verification_ms = internal::MillisecondsSince(start);
}

void LoopDetector::Impl::VerifyIsland(const Island& island, const IndexedFrame& frame, const Features& features, double factor,
                                      DetectionResult* r) {
  const FeatureVector& fv = frame.groups;
  // Candidates: the island's best frame first, then the next best scores.
  std::vector<QueryResult> candidates = island.members;
  std::stable_sort(candidates.begin(), candidates.end(), [](const QueryResult& a, const QueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.frame < b.frame);
  });
  candidates.resize(std::min<std::size_t>(candidates.size(), static_cast<std::size_t>(options.verify_candidates)));
  // Candidates are compared without the pose (it costs ~2 ms); the chosen one gets it below.
  bool have_best = false;
  for (const QueryResult& c : candidates) {
    GeometricVerificationResult v = VerifyAgainst(features, fv, c.frame, PoseMode::kNone);
    ++r->candidates_verified;
    bool better = !have_best || (v.verified && !r->verification.verified);
    if (have_best && v.verified == r->verification.verified) better = v.num_inliers > r->verification.num_inliers;
    if (better) {
      have_best = true;
      r->verification = std::move(v);
      r->candidate = c.frame;
      r->nss = c.score;
      r->score = c.score * factor;
    }
  }
  if (have_best)
    r->inlier_flow_px = internal::MedianInlierFlow(r->verification, features, frame_features[static_cast<std::size_t>(r->candidate)],
                                                   intrinsics);
  if (options.mode == DetectorMode::kLocalise && r->verification.verified) {
    // The localisation needs the pose: without intrinsics or pose estimation nothing is localised.
    if (intrinsics && options.verification.estimate_pose)
      r->verification = VerifyAgainst(features, fv, static_cast<FrameId>(r->candidate), PoseMode::kFull);
    if (!r->verification.verified) {
      r->status = DetectionStatus::kFailedGeometry;
    } else if (!intrinsics || !options.verification.estimate_pose) {
      r->status = DetectionStatus::kNotLocalised;
    } else {
      Localise(frame, features, r);  // a candidate without a pose is no view, its neighbours may be
    }
    return;
  }
  if (r->verification.verified && intrinsics && options.verification.estimate_pose) {
    const auto match = static_cast<FrameId>(r->candidate);
    r->verification = VerifyAgainst(features, fv, match, PoseMode::kFull);
    if (r->verification.verified && options.pose_walk_steps > 0 && !PoseWalk(frame, features, r)) {
      r->status = DetectionStatus::kFailedGeometry;
      return;
    }
  }
  if (r->verification.verified) {
    r->status = DetectionStatus::kLoop;
    r->match = r->candidate;
  } else {
    r->status = DetectionStatus::kFailedGeometry;
  }
}

GeometricVerificationResult LoopDetector::Impl::VerifyAgainst(const Features& features, const FeatureVector& fv,
                                                               FrameId candidate, PoseMode mode) const {
  const std::optional<CameraIntrinsics> k = mode == PoseMode::kNone ? std::nullopt : intrinsics;
  const GeometricVerifier& v = mode == PoseMode::kWalkStep ? walk_verifier : verifier;
  auto verify = [&] { return v.Verify(features, fv, frame_features[candidate], index->Groups(candidate), k); };
  if (!replay) return verify();
  const auto query = static_cast<FrameId>(index->size());  // the frame being processed
  const std::string& options_key = mode == PoseMode::kWalkStep ? walk_verification_key : verification_key;
  const auto key = std::make_tuple(options_key, query, candidate, k.has_value());
  {
    std::lock_guard<std::mutex> lock(replay->mutex);
    auto it = replay->verifications.find(key);
    if (it != replay->verifications.end()) {
      ++replay->hits;
      return it->second;
    }
  }
  GeometricVerificationResult result = verify();
  std::lock_guard<std::mutex> lock(replay->mutex);
  if (replay->verifications.emplace(key, result).second) ++replay->misses;
  return result;
}

std::vector<QueryResult> LoopDetector::Impl::CachedQuery(const IndexedFrame& frame, std::int64_t last) const {
  if (!replay) return index->Query(frame, options.max_db_results, last);
  const auto key = std::make_tuple(index_key, static_cast<FrameId>(index->size()), options.max_db_results, last);
  {
    std::lock_guard<std::mutex> lock(replay->mutex);
    auto it = replay->queries.find(key);
    if (it != replay->queries.end()) return it->second;
  }
  auto results = index->Query(frame, options.max_db_results, last);
  std::lock_guard<std::mutex> lock(replay->mutex);
  replay->queries.emplace(key, results);
  return results;
}

IndexedFrame LoopDetector::Impl::CachedDescribe(const Features& features) const {
  if (!replay) return index->DescribeFeatures(features);
  const std::size_t frame = index->size();
  const std::uint64_t hash = DescriptorHash(features);
  {
    std::lock_guard<std::mutex> lock(replay->mutex);
    auto& cached = replay->transforms[index_key];
    if (frame < cached.size()) {
      if (cached[frame].descriptor_hash != hash)
        throw InvalidArgumentError("replay cache: frame " + std::to_string(frame) + " differs from the frame cached before");
      return cached[frame].frame;
    }
  }
  IndexedFrame described = index->DescribeFeatures(features);
  std::lock_guard<std::mutex> lock(replay->mutex);
  auto& cached = replay->transforms[index_key];
  if (frame == cached.size()) cached.push_back({hash, described});
  return described;
}

std::uint64_t DescriptorHash(const Features& features, std::uint64_t seed) {
  if (features.orb()) return internal::Hash64(features.descriptors.data(), features.descriptors.size() * sizeof(Descriptor256), seed);
  const std::uint64_t kind = static_cast<std::uint64_t>(features.kind) << 32 | static_cast<std::uint32_t>(features.width);
  const std::uint64_t h = internal::Hash64(features.binary.data(), features.binary.size(), seed ^ kind);
  return internal::Hash64(features.floats.data(), features.floats.size() * sizeof(float), h);
}

std::shared_ptr<ReplayCache> MakeReplayCache() { return std::make_shared<ReplayCache>(); }
ReplayCacheStats GetReplayCacheStats(ReplayCache& cache) {
  std::lock_guard<std::mutex> lock(cache.mutex);
  return {cache.misses, cache.hits};
}

void LoopDetector::UseReplayCache(std::shared_ptr<ReplayCache> cache) {
  impl_->replay = std::move(cache);
  const std::string index = "|" + impl_->index_key;
  impl_->verification_key = internal::VerificationKey(impl_->options.verification) + index;
  impl_->walk_verification_key = internal::VerificationKey(WalkVerificationOptions(impl_->options)) + index;
}

namespace internal {
std::unique_ptr<PlaceIndex> MakeTreeIndex(std::shared_ptr<const Vocabulary> vocabulary, const LoopDetectorOptions& options) {
  options.Check();  // option errors first, as for any index
  if (!vocabulary || vocabulary->empty()) throw InvalidArgumentError("LoopDetector needs a non-empty vocabulary");
  if (options.direct_index_levels_up >= vocabulary->levels())
    throw InvalidArgumentError("direct_index_levels_up must be below the vocabulary depth");
  return std::make_unique<VocabularyTreeIndex>(std::move(vocabulary), options.direct_index_levels_up);
}
}  // namespace internal

LoopDetector::LoopDetector(std::shared_ptr<const Vocabulary> vocabulary, const LoopDetectorOptions& options,
                           const FeatureExtractorOptions& feature_options, std::optional<CameraIntrinsics> intrinsics)
    : LoopDetector(internal::MakeTreeIndex(std::move(vocabulary), options), options, feature_options,
                   intrinsics) {}

LoopDetector::LoopDetector(std::unique_ptr<PlaceIndex> index, const LoopDetectorOptions& options,
                           const FeatureExtractorOptions& feature_options, std::optional<CameraIntrinsics> intrinsics) {
  if (!index) throw InvalidArgumentError("LoopDetector needs a place index");
  if (index->size() != 0) throw InvalidArgumentError("LoopDetector needs an empty place index");
  if (const auto* tree = dynamic_cast<const VocabularyTreeIndex*>(index.get());
      tree && tree->database().direct_index_levels_up() != options.direct_index_levels_up)
    throw InvalidArgumentError("the vocabulary tree index has its direct index " +
                               std::to_string(tree->database().direct_index_levels_up()) +
                               " levels up, the options ask for " + std::to_string(options.direct_index_levels_up));
  impl_ = std::make_unique<Impl>(std::move(index), options, feature_options, intrinsics);
  impl_->index_key = impl_->index->Description();
}

LoopDetector::~LoopDetector() = default;
LoopDetector::LoopDetector(LoopDetector&&) noexcept = default;
LoopDetector& LoopDetector::operator=(LoopDetector&&) noexcept = default;

DetectionResult LoopDetector::Process(const cv::Mat& image, double timestamp_s, const std::optional<OdometryPose>& odometry) {
  const auto start = std::chrono::steady_clock::now();
  Features features = impl_->extractor.Extract(image);
  return Process(std::move(features), timestamp_s, odometry, internal::MillisecondsSince(start));
}

DetectionResult LoopDetector::Process(Features features, double timestamp_s, double features_ms) {
  return Process(std::move(features), timestamp_s, std::nullopt, features_ms);
}

DetectionResult LoopDetector::Process(Features features, double timestamp_s, const std::optional<OdometryPose>& odometry,
                                      double features_ms) {
  return impl_->ProcessFrame(std::nullopt, std::move(features), timestamp_s, odometry, features_ms);
}

DetectionResult LoopDetector::ProcessKeyframe(KeyframeId id, Features features, double timestamp_s,
                                              const std::optional<OdometryPose>& odometry) {
  return impl_->ProcessFrame(id, std::move(features), timestamp_s, odometry, 0.0);
}

void LoopDetector::Impl::CheckFrame(const Features& features, double timestamp_s,
                                    const std::optional<OdometryPose>& pose) const {
  if (pose && !internal::IsValidOdometryPose(*pose))
    throw InvalidArgumentError("odometry pose must be finite with a unit quaternion");
  internal::ValidateFeatures(features, "Features");
  if (!timestamps.empty() && !(timestamp_s >= timestamps.back()))
    throw InvalidArgumentError("timestamp " + std::to_string(timestamp_s) + " s is before the previous frame's (" +
                               std::to_string(timestamps.back()) + " s)");
}

KeyframeId LoopDetector::Impl::NewKeyframeId(std::optional<KeyframeId> id) const {
  const KeyframeId chosen = id.value_or(static_cast<KeyframeId>(index->size()));
  if (chosen < 0) throw InvalidArgumentError("keyframe id " + std::to_string(chosen) + " is negative");
  if (frame_of_keyframe.count(chosen))
    throw InvalidArgumentError("keyframe id " + std::to_string(chosen) + " is already taken (frame " +
                               std::to_string(frame_of_keyframe.at(chosen)) + ")");
  return chosen;
}

// The most recent queried result (add-only keyframes are skipped): the one a pending
// confirmation waits on. -1 when there is none.
static std::int64_t LastQueried(const std::vector<DetectionResult>& results) {
  for (std::size_t i = results.size(); i-- > 0;)
    if (results[i].status != DetectionStatus::kNotQueried) return static_cast<std::int64_t>(i);
  return -1;
}

DetectionResult LoopDetector::Impl::ProcessFrame(std::optional<KeyframeId> id, Features features, double timestamp_s,
                                                 const std::optional<OdometryPose>& pose, double features_ms) {
  CheckFrame(features, timestamp_s, pose);
  const KeyframeId keyframe = NewKeyframeId(id);
  const auto start = std::chrono::steady_clock::now();
  // Old-pair verifications are reused across queries only while they cannot change (checkpoints
  // do not hold them: a resumed run must decide as if it had never stopped).
  if (index->GroupsChangeWithAdds()) old_pairs.clear();
  DetectionResult r;
  r.query = static_cast<FrameId>(index->size());
  r.query_id = keyframe;
  r.timestamp_s = timestamp_s;
  r.num_features = static_cast<int>(features.size());
  r.times.features_ms = features_ms;
  IndexedFrame frame = CachedDescribe(features);
  r.times.transform_ms = internal::MillisecondsSince(start);
  Detect(frame, features, &window, &r);
  if (r.match >= 0) r.match_id = keyframe_ids[static_cast<std::size_t>(r.match)];
  if (options.confirm_window > 0 && r.status == DetectionStatus::kLoop) r.status = DetectionStatus::kPendingConfirmation;
  // The previous query's pending loop is confirmed by this frame's verified match near it.
  std::optional<std::pair<std::size_t, DetectionStatus>> resolved;
  const std::int64_t previous_index = LastQueried(results);
  if (previous_index >= 0 && results[static_cast<std::size_t>(previous_index)].status == DetectionStatus::kPendingConfirmation) {
    const DetectionResult& previous = results[static_cast<std::size_t>(previous_index)];
    const bool confirmed = r.status == DetectionStatus::kPendingConfirmation &&
                           std::abs(r.match - previous.match) <= options.confirm_window;
    resolved.emplace(static_cast<std::size_t>(previous_index), confirmed ? DetectionStatus::kLoop : DetectionStatus::kUnconfirmed);
    if (confirmed) r.confirmed_frame = static_cast<std::int64_t>(previous.query);
  }
  Append(std::move(frame), std::move(features), timestamp_s, pose, keyframe, r, resolved);
  r.times.total_ms = features_ms + internal::MillisecondsSince(start);
  {
    std::unique_lock<std::shared_mutex> lock(results_mutex);
    results.back().times.total_ms = r.times.total_ms;
  }
  return r;
}

void LoopDetector::Impl::Append(IndexedFrame frame, Features features, double timestamp_s,
                                const std::optional<OdometryPose>& pose, KeyframeId id, const DetectionResult& r,
                                std::optional<std::pair<std::size_t, DetectionStatus>> resolved) {
  index->Add(frame);
  timestamps.push_back(timestamp_s);
  odometry.push_back(pose);
  frame_features.push_back(std::move(features));
  last = std::move(frame);
  std::unique_lock<std::shared_mutex> lock(results_mutex);
  keyframe_ids.push_back(id);
  frame_of_keyframe.emplace(id, static_cast<FrameId>(keyframe_ids.size() - 1));
  if (resolved) {
    results[resolved->first].status = resolved->second;
    num_loops += resolved->second == DetectionStatus::kLoop;
  }
  results.push_back(r);
  num_loops += r.status == DetectionStatus::kLoop;
  num_postings = index->num_entries();
}

void LoopDetector::AddKeyframe(KeyframeId id, Features features, double timestamp_s, const std::optional<OdometryPose>& pose) {
  Impl& d = *impl_;
  d.CheckFrame(features, timestamp_s, pose);
  const KeyframeId keyframe = d.NewKeyframeId(id);
  const auto start = std::chrono::steady_clock::now();
  if (d.index->GroupsChangeWithAdds()) d.old_pairs.clear();
  DetectionResult r;
  r.status = DetectionStatus::kNotQueried;
  r.query = static_cast<FrameId>(d.index->size());
  r.query_id = keyframe;
  r.timestamp_s = timestamp_s;
  r.num_features = static_cast<int>(features.size());
  IndexedFrame frame = d.CachedDescribe(features);
  r.times.transform_ms = internal::MillisecondsSince(start);
  r.times.total_ms = r.times.transform_ms;
  d.Append(std::move(frame), std::move(features), timestamp_s, pose, keyframe, r, std::nullopt);
}

DetectionResult LoopDetector::Query(const Features& features, double timestamp_s, const std::optional<OdometryPose>& pose) const {
  Impl& d = *impl_;
  d.CheckFrame(features, timestamp_s, pose);
  // The replay cache keys verifications by the number of the frame being processed, which a
  // query shares with the next added frame: it is set aside for the query.
  struct SetAside {
    Impl& d;
    std::shared_ptr<ReplayCache> replay;
    explicit SetAside(Impl& impl) : d(impl), replay(std::move(impl.replay)) {}
    ~SetAside() { d.replay = std::move(replay); }
  } set_aside(d);
  const auto start = std::chrono::steady_clock::now();
  if (d.index->GroupsChangeWithAdds()) d.old_pairs.clear();
  DetectionResult r;
  r.query = static_cast<FrameId>(d.index->size());
  r.timestamp_s = timestamp_s;
  r.num_features = static_cast<int>(features.size());
  const IndexedFrame frame = d.index->DescribeFeatures(features);
  r.times.transform_ms = internal::MillisecondsSince(start);
  TemporalWindow window = d.window;  // the decision sees the window; the detector keeps its own
  d.Detect(frame, features, &window, &r);
  if (r.match >= 0) r.match_id = d.keyframe_ids[static_cast<std::size_t>(r.match)];
  r.times.total_ms = internal::MillisecondsSince(start);
  return r;
}

std::int64_t LoopDetector::FrameOfKeyframe(KeyframeId id) const {
  std::shared_lock<std::shared_mutex> lock(impl_->results_mutex);
  auto it = impl_->frame_of_keyframe.find(id);
  return it == impl_->frame_of_keyframe.end() ? -1 : static_cast<std::int64_t>(it->second);
}

KeyframeId LoopDetector::keyframe_id(FrameId frame) const {
  std::shared_lock<std::shared_mutex> lock(impl_->results_mutex);
  if (frame >= impl_->keyframe_ids.size()) throw std::out_of_range("no keyframe for frame " + std::to_string(frame));
  return impl_->keyframe_ids[frame];
}

std::size_t LoopDetector::num_frames() const {
  std::shared_lock<std::shared_mutex> lock(impl_->results_mutex);
  return impl_->results.size();
}

DetectionResult LoopDetector::result(FrameId frame) const {
  std::shared_lock<std::shared_mutex> lock(impl_->results_mutex);
  if (frame >= impl_->results.size()) throw std::out_of_range("no result for frame " + std::to_string(frame));
  return impl_->results[frame];
}

std::vector<DetectionResult> LoopDetector::loops() const {
  std::shared_lock<std::shared_mutex> lock(impl_->results_mutex);
  std::vector<DetectionResult> out;
  for (const DetectionResult& r : impl_->results)
    if (r.status == DetectionStatus::kLoop) out.push_back(r);
  return out;
}

DetectorStats LoopDetector::stats() const {
  std::shared_lock<std::shared_mutex> lock(impl_->results_mutex);
  return {impl_->results.size(), impl_->num_loops, impl_->num_postings};
}

const LoopDetectorOptions& LoopDetector::options() const { return impl_->options; }
const PlaceIndex& LoopDetector::index() const { return *impl_->index; }
const Features& LoopDetector::features(FrameId frame) const { return impl_->frame_features.at(frame); }

}  // namespace loopdetect
