#include "loopdetect/loop_detector.h"

#include <algorithm>
#include <functional>
#include <chrono>
#include <mutex>
#include <stdexcept>

#include "loopdetect/detector/loop_detector_impl.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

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
  }
  return "unknown";
}

void LoopDetectorOptions::Check() const {
  std::string errors;
  auto require = [&](bool ok, const std::string& what) {
    if (!ok) errors += " " + what + ";";
  };
  require(direct_index_levels_up >= 0, "direct_index_levels_up must be >= 0");
  require(max_db_results >= 1, "max_db_results must be >= 1");
  require(min_nss_factor >= 0.0, "min_nss_factor must be >= 0");
  require(alpha >= 0.0, "alpha must be >= 0");
  require(dislocal_s >= 0.0, "dislocal_s must be >= 0");
  require(islands.max_intragroup_gap >= 1, "max_intragroup_gap must be >= 1");
  require(islands.min_matches_per_group >= 1, "min_matches_per_group must be >= 1");
  require(k >= 0, "k must be >= 0");
  require(max_distance_between_groups >= 0, "max_distance_between_groups must be >= 0");
  require(max_distance_between_queries >= 1, "max_distance_between_queries must be >= 1");
  require(verify_candidates >= 1, "verify_candidates must be >= 1");
  if (!errors.empty()) throw InvalidArgumentError("invalid detector options:" + errors);
  verification.Check();
}

void LoopDetector::Impl::Detect(const BowVector& bow, const FeatureVector& fv, const Features& features,
                                DetectionResult* r) {
  const FrameId query = r->query;
  const std::int64_t last = LastEligibleFrame(query, r->timestamp_s);
  if (last < 0) {
    r->status = DetectionStatus::kCloseMatchesOnly;
    return;
  }
  auto start = std::chrono::steady_clock::now();
  std::vector<QueryResult> matches = database.Query(bow, options.max_db_results, last);
  r->times.query_ms = MillisecondsSince(start);
  if (matches.empty()) {
    r->status = DetectionStatus::kNoDatabaseResults;
    return;
  }
  start = std::chrono::steady_clock::now();
  auto stop = [&](DetectionStatus status) {
    r->status = status;
    r->times.islands_ms = MillisecondsSince(start);
  };
  r->candidate = matches.front().frame;
  r->score = matches.front().score;
  r->nss = matches.front().score;
  double factor = 1.0;
  if (options.use_nss) {
    factor = database.vocabulary().Score(bow, last_bow);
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
  r->consistent_entries = window.Update(*island, query);
  if (r->consistent_entries <= options.k) return stop(DetectionStatus::kNoTemporalConsistency);
  r->times.islands_ms = MillisecondsSince(start);
  start = std::chrono::steady_clock::now();
  VerifyIsland(*island, fv, features, factor, r);
  r->times.verification_ms = MillisecondsSince(start);
}

void LoopDetector::Impl::VerifyIsland(const Island& island, const FeatureVector& fv, const Features& features,
                                      double factor, DetectionResult* r) {
  // Candidates: the island's best frame first, then the next best scores.
  std::vector<QueryResult> candidates = island.members;
  std::stable_sort(candidates.begin(), candidates.end(), [](const QueryResult& a, const QueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.frame < b.frame);
  });
  candidates.resize(std::min<std::size_t>(candidates.size(), static_cast<std::size_t>(options.verify_candidates)));
  bool have_best = false;
  for (const QueryResult& c : candidates) {
    GeometricVerificationResult v =
        verifier.Verify(features, fv, frame_features[c.frame], database.direct_index(c.frame), intrinsics);
    ++r->candidates_verified;
    const bool better = !have_best || (v.verified && !r->verification.verified) ||
                        (v.verified == r->verification.verified && v.num_inliers > r->verification.num_inliers);
    if (better) {
      have_best = true;
      r->verification = std::move(v);
      r->candidate = c.frame;
      r->nss = c.score;
      r->score = c.score * factor;
    }
  }
  if (r->verification.verified) {
    r->status = DetectionStatus::kLoop;
    r->match = r->candidate;
  } else {
    r->status = DetectionStatus::kFailedGeometry;
  }
}

LoopDetector::LoopDetector(std::shared_ptr<const Vocabulary> vocabulary, const LoopDetectorOptions& options,
                           const FeatureExtractorOptions& feature_options, std::optional<CameraIntrinsics> intrinsics)
    : impl_(std::make_unique<Impl>(std::move(vocabulary), options, feature_options, intrinsics)) {
  if (options.direct_index_levels_up >= impl_->database.vocabulary().levels())
    throw InvalidArgumentError("direct_index_levels_up must be below the vocabulary depth");
}

LoopDetector::~LoopDetector() = default;
LoopDetector::LoopDetector(LoopDetector&&) noexcept = default;
LoopDetector& LoopDetector::operator=(LoopDetector&&) noexcept = default;

DetectionResult LoopDetector::Process(const cv::Mat& image, double timestamp_s) {
  const auto start = std::chrono::steady_clock::now();
  Features features = impl_->extractor.Extract(image);
  return Process(std::move(features), timestamp_s, MillisecondsSince(start));
}

DetectionResult LoopDetector::Process(Features features, double timestamp_s, double features_ms) {
  Impl& d = *impl_;
  if (features.keypoints.size() != features.descriptors.size())
    throw InvalidArgumentError("Features with " + std::to_string(features.keypoints.size()) + " keypoints and " +
                               std::to_string(features.descriptors.size()) + " descriptors");
  if (!d.timestamps.empty() && !(timestamp_s >= d.timestamps.back()))
    throw InvalidArgumentError("timestamp " + std::to_string(timestamp_s) + " s is before the previous frame's (" +
                               std::to_string(d.timestamps.back()) + " s)");
  const auto start = std::chrono::steady_clock::now();
  DetectionResult r;
  r.query = static_cast<FrameId>(d.database.size());
  r.timestamp_s = timestamp_s;
  r.num_features = static_cast<int>(features.size());
  r.times.features_ms = features_ms;
  BowVector bow;
  FeatureVector fv;
  d.database.vocabulary().Transform(features.descriptors, d.options.direct_index_levels_up, &bow, &fv);
  r.times.transform_ms = MillisecondsSince(start);
  d.Detect(bow, fv, features, &r);
  d.database.Add(bow, fv);
  d.timestamps.push_back(timestamp_s);
  d.frame_features.push_back(std::move(features));
  d.last_bow = std::move(bow);
  r.times.total_ms = features_ms + MillisecondsSince(start);
  {
    std::unique_lock<std::shared_mutex> lock(d.results_mutex);
    d.results.push_back(r);
    d.num_loops += r.status == DetectionStatus::kLoop;
    d.num_postings = d.database.num_postings();
  }
  return r;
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
const Database& LoopDetector::database() const { return impl_->database; }
const Features& LoopDetector::features(FrameId frame) const { return impl_->frame_features.at(frame); }

}  // namespace loopdetect
