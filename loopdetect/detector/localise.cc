// DetectorMode::kLocalise: where is the query on the old path? With odometry (locally metric), the
// points the candidate shares with the old frames before and after it are triangulated with their
// odometry poses, and the query's absolute pose against them puts it in metres beside the old
// path. Without odometry, the candidate and its neighbours are verified against the query with
// the pose; each gives the direction from its camera to the query camera, and placed in the
// candidate camera's frame (the old frames' own relative poses, their spacing as the unit) the
// rays meet at the query's position. Either way the match becomes the old frame nearest to it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <utility>
#include <vector>

#include "loopdetect/detector/loop_detector_impl.h"
#include "loopdetect/detector/path_localisation.h"
#include "loopdetect/verification/absolute_pose.h"

namespace loopdetect {
namespace {

using internal::OldView;

// Old frames farther than this from the centre frame are not searched for the nearest one.
constexpr int kPathSearchFrames = 30;
// A stopped old camera: the search for an old frame half a loop distance away gives up here.
constexpr int kMaxStepFrames = 50;
// Steps along the old path towards a query that every view sees ahead (or behind): 8 steps of
// half a loop distance, 16 m with the KITTI radius.
constexpr int kMaxExtensions = 8;
// Bisections of a bracket: 3 narrow 8 frames to 1.
constexpr int kMaxBisections = 3;
// The query's absolute pose against the old frames' points: an inlier reprojects within 3 px (the
// points carry the old pair's own 2 px of error), and 12 inliers (the fundamental matrix's
// minimum, DLoopDetector's) make it.
constexpr double kStructureThresholdPx = 3.0;
constexpr int kStructureMinInliers = 12;

internal::CameraPose PoseOf(const OdometryPose& odometry) {
  internal::CameraPose pose;
  pose.rotation = odometry.rotation.toRotationMatrix();
  pose.centre = odometry.centre;
  return pose;
}

Eigen::Vector2d Pixel(const Keypoint& k) { return Eigen::Vector2d(k.x, k.y); }

}  // namespace

const GeometricVerificationResult& LoopDetector::Impl::VerifyOldPair(FrameId a, FrameId b, bool pose) const {
  const auto key = std::make_tuple(a, b, pose);
  auto it = old_pairs.find(key);
  if (it != old_pairs.end()) return it->second;
  // Memo bounded: a loop segment moves forward, so the oldest entries are the stale ones.
  if (old_pairs.size() > 4096) old_pairs.clear();
  const std::optional<CameraIntrinsics> k = pose ? intrinsics : std::nullopt;
  return old_pairs.emplace(key, walk_verifier.Verify(frame_features[a], index->Groups(a), frame_features[b], index->Groups(b), k))
      .first->second;
}

internal::RayIntersection LoopDetector::Impl::LocaliseByStructure(const IndexedFrame& query, const Features& features,
                                                                  const std::vector<std::int64_t>& old,
                                                                  DetectionResult* r,
                                                                  internal::CameraPose* metric_pose,
                                                                  internal::PoseCovariance* metric_covariance) const {
  const std::int64_t candidate = r->candidate;
  auto pose_of = [&](std::int64_t f) { return PoseOf(*odometry[static_cast<std::size_t>(f)]); };
  auto keypoint = [&](std::int64_t f, int i) { return Pixel(frame_features[static_cast<std::size_t>(f)].keypoints[static_cast<std::size_t>(i)]); };
  // Points the old frames share, triangulated with their odometry poses (locally metric: over the
  // few metres between them the drift is millimetres), indexed by the keypoint of each old frame
  // that sees them.
  struct OldPoint {
    Eigen::Vector3d x;
    Eigen::Matrix3d covariance;  // per unit pixel variance
    std::int64_t a, b;           // the old frames it was triangulated from
  };
  std::map<std::pair<std::int64_t, int>, OldPoint> points;
  const internal::TriangulationOptions triangulation;
  // Every pair of old frames, the widest baseline first (its points are the better determined;
  // a keypoint keeps the first point it gets).
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  for (std::size_t i = 0; i < old.size(); ++i)
    for (std::size_t j = i + 1; j < old.size(); ++j) pairs.emplace_back(old[i], old[j]);
  auto baseline = [&](const std::pair<std::int64_t, std::int64_t>& p) { return (pose_of(p.first).centre - pose_of(p.second).centre).norm(); };
  std::stable_sort(pairs.begin(), pairs.end(), [&](const auto& x, const auto& y) { return baseline(x) > baseline(y); });
  for (const auto& [a, b] : pairs) {
    const GeometricVerificationResult& pair = VerifyOldPair(static_cast<FrameId>(a), static_cast<FrameId>(b), false);
    if (!pair.verified) continue;
    for (const FeatureMatch& m : pair.inliers) {
      const std::optional<Eigen::Vector3d> x =
          internal::Triangulate(*intrinsics, pose_of(a), keypoint(a, m.query_index), pose_of(b), keypoint(b, m.match_index), triangulation);
      if (!x) continue;
      const OldPoint point{*x, internal::TriangulationCovariance(*intrinsics, pose_of(a), pose_of(b), *x), a, b};
      points.emplace(std::make_pair(a, m.query_index), point);
      points.emplace(std::make_pair(b, m.match_index), point);
    }
  }
  // The query's keypoints matched to those points (through the candidate's verification, then the
  // neighbours'); a query keypoint counts once.
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Matrix3d> world_covariances;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<std::pair<std::int64_t, std::int64_t>> seen_by;
  std::vector<bool> used(features.keypoints.size(), false);
  auto add = [&](std::int64_t f, const std::vector<FeatureMatch>& inliers) {
    for (const FeatureMatch& m : inliers) {
      auto it = points.find(std::make_pair(f, m.match_index));
      if (it == points.end() || used[static_cast<std::size_t>(m.query_index)]) continue;
      used[static_cast<std::size_t>(m.query_index)] = true;
      world.push_back(it->second.x);
      world_covariances.push_back(it->second.covariance);
      seen_by.emplace_back(it->second.a, it->second.b);
      pixels.push_back(Pixel(features.keypoints[static_cast<std::size_t>(m.query_index)]));
    }
  };
  if (points.empty()) return {};
  add(candidate, r->verification.inliers);
  for (const std::int64_t f : old) {
    if (f == candidate) continue;
    const GeometricVerificationResult w = VerifyAgainst(features, query.groups, static_cast<FrameId>(f), PoseMode::kNone);
    ++r->candidates_verified;
    if (w.verified) add(f, w.inliers);
  }
  internal::AbsolutePoseOptions absolute;
  absolute.threshold_px = kStructureThresholdPx;
  absolute.min_inliers = kStructureMinInliers;
  absolute.seed = options.verification.seed;
  const internal::AbsolutePose pose = internal::EstimateAbsolutePose(*intrinsics, world, pixels, absolute, world_covariances);
  internal::RayIntersection where;
  if (!pose.found) return where;
  where.localised = true;
  where.query = pose.pose.centre;
  *metric_pose = pose.weighted_pose;
  *metric_covariance = pose.covariance;
  // The views: the old frames whose points the pose explains.
  std::vector<std::int64_t> views;
  for (std::size_t i = 0; i < world.size(); ++i)
    if (pose.inlier[i]) {
      views.push_back(seen_by[i].first);
      views.push_back(seen_by[i].second);
    }
  std::sort(views.begin(), views.end());
  where.views_used = static_cast<int>(std::unique(views.begin(), views.end()) - views.begin());
  return where;
}

internal::RayIntersection LoopDetector::Impl::LocaliseByRays(
    const IndexedFrame& query, const Features& features, const std::vector<std::int64_t>& frames,
    const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& flat, DetectionResult* r,
    std::vector<std::pair<std::int64_t, Eigen::Vector3d>>* path) const {
  const std::int64_t last = LastEligibleFrame(r->query, r->timestamp_s);
  const std::int64_t candidate = r->candidate;
  auto step = [&](std::int64_t f, int direction) { return FrameStep(f, direction, last); };
  // Old frame f as a view in the candidate camera's frame: f at |f - candidate| steps (constant
  // speed over a few steps) in the direction its own verification against the candidate gives.
  // Nothing when f does not verify.
  auto view_of = [&](std::int64_t f) -> std::optional<OldView> {
    const GeometricVerificationResult* v = &r->verification;
    GeometricVerificationResult w;
    if (f == candidate && !v->has_pose) return std::nullopt;
    if (f != candidate) {
      w = VerifyAgainst(features, query.groups, static_cast<FrameId>(f), PoseMode::kWalkStep);
      ++r->candidates_verified;
      if (!w.verified || !w.has_pose) return std::nullopt;
      v = &w;
    }
    OldView view;
    view.frame = f;
    if (f == candidate) {
      view.bearing = v->translation.normalized();
    } else {
      const GeometricVerificationResult& old = VerifyOldPair(static_cast<FrameId>(candidate), static_cast<FrameId>(f), true);
      if (!old.verified || !old.has_pose) return std::nullopt;
      const double steps = static_cast<double>(std::abs(f - candidate)) / options.localisation_step_frames;
      view.centre = -(old.rotation.transpose() * old.translation).normalized() * steps;
      view.bearing = (old.rotation.transpose() * v->translation).normalized();
    }
    view.centre = flat(view.centre);
    view.bearing = flat(view.bearing);
    // A bearing within 30 degrees of the vertical tells nothing in the ground plane.
    if (view.bearing.norm() < 0.5) return std::nullopt;
    view.bearing.normalize();
    return view;
  };
  std::vector<OldView> views;
  for (const std::int64_t f : frames)
    if (std::optional<OldView> v = view_of(f)) views.push_back(*v);
  // Direction of the old path: from the first view to the last, or the candidate camera's axis.
  Eigen::Vector3d along = flat(Eigen::Vector3d::UnitZ());
  if (views.size() >= 2 && (views.back().centre - views.front().centre).norm() > 1e-9)
    along = (views.back().centre - views.front().centre).normalized();
  // While every view sees the query ahead (behind), the old path has not reached it yet: on
  // along the path until a view sees it behind (ahead), a frame does not verify, or the path ends.
  auto ahead = [&](const OldView& v) { return v.bearing.dot(along) > 0.0; };
  for (int k = 0; k < kMaxExtensions && !views.empty(); ++k) {
    const bool any_ahead = std::any_of(views.begin(), views.end(), ahead);
    const bool all_ahead = std::all_of(views.begin(), views.end(), ahead);
    if (any_ahead && !all_ahead) break;
    const int direction = all_ahead ? 1 : -1;
    const std::int64_t end = all_ahead ? views.back().frame : views.front().frame;
    const std::int64_t next = step(end, direction);
    if (next == end) break;
    std::optional<OldView> v = view_of(next);
    if (!v) break;
    if (all_ahead) views.push_back(*v); else views.insert(views.begin(), *v);
  }
  // The bracket: consecutive views, the first seeing the query ahead, the second behind.
  internal::PathPrior prior;
  prior.along = along.normalized();
  for (const OldView& v : views) prior.centre += v.centre / static_cast<double>(views.size());
  for (std::size_t i = 0; i + 1 < views.size(); ++i) {
    if (!ahead(views[i]) || ahead(views[i + 1])) continue;
    // Narrow the bracket by bisection down to neighbouring old frames: on the old path the rays
    // tell nothing more, the bracket is where the query is.
    for (int k = 0; k < kMaxBisections && views[i + 1].frame - views[i].frame > 1; ++k) {
      std::optional<OldView> v = view_of((views[i].frame + views[i + 1].frame) / 2);
      if (!v) break;
      const bool mid_ahead = ahead(*v);
      views.insert(views.begin() + static_cast<std::ptrdiff_t>(i) + 1, *v);
      if (mid_ahead) ++i;
    }
    prior.bracketed = true;
    prior.centre = 0.5 * (views[i].centre + views[i + 1].centre);
    break;
  }
  const internal::RayIntersection where = internal::IntersectRays(views, options.localisation_max_ray_error_deg, prior);
  // The old path: the views' centres joined piecewise linearly (constant speed between them).
  if (where.localised) {
    for (std::size_t i = 0; i + 1 < views.size(); ++i)
      for (std::int64_t f = views[i].frame; f < views[i + 1].frame; ++f) {
        const double s = static_cast<double>(f - views[i].frame) / static_cast<double>(views[i + 1].frame - views[i].frame);
        path->emplace_back(f, (1.0 - s) * views[i].centre + s * views[i + 1].centre);
      }
    path->emplace_back(views.back().frame, views.back().centre);
  }
  return where;
}

std::int64_t LoopDetector::Impl::FrameStep(std::int64_t f, int direction, std::int64_t last) const {
  return std::max<std::int64_t>(0, std::min<std::int64_t>(last, f + direction * options.localisation_step_frames));
}

void LoopDetector::Impl::Localise(const IndexedFrame& query, const Features& features,
                                  DetectionResult* r) const {
  const std::int64_t last = LastEligibleFrame(r->query, r->timestamp_s);
  auto has_odometry = [&](std::int64_t f) { return odometry[static_cast<std::size_t>(f)].has_value(); };
  auto centre_of = [&](std::int64_t f) { return odometry[static_cast<std::size_t>(f)]->centre; };
  const std::int64_t candidate = r->candidate;
  const bool metric = has_odometry(candidate);
  // The next old frame from f in `direction`: half a loop distance away along the old path with
  // odometry, localisation_step_frames without; f itself when there is none.
  auto step = [&](std::int64_t f, int direction) {
    if (!metric) return FrameStep(f, direction, last);
    std::int64_t g = f;
    for (int k = 0; k < kMaxStepFrames; ++k) {
      const std::int64_t next = g + direction;
      if (next < 0 || next > last || !has_odometry(next)) break;
      g = next;
      if ((centre_of(g) - centre_of(f)).norm() >= 0.5 * options.max_loop_distance_m) break;
    }
    return g;
  };
  // Both cameras ride on the road: the localisation is in the ground plane (orthogonal to the
  // candidate camera's up axis, -y in the camera convention). The heights of the old frames do
  // not tell where along the road the query is, and a bearing's vertical part is noise at these
  // baselines (the translation direction is weakest across the facades' rows).
  const Eigen::Vector3d up = metric ? Eigen::Vector3d(odometry[static_cast<std::size_t>(candidate)]->rotation * -Eigen::Vector3d::UnitY())
                                    : Eigen::Vector3d(-Eigen::Vector3d::UnitY());
  auto flat = [&](const Eigen::Vector3d& x) -> Eigen::Vector3d { return x - x.dot(up) * up; };

  // Old frames in frame order (a step at the end of the old path returns the candidate itself).
  // With odometry three steps each way: pairs of old frames up to three loop distances apart give
  // the points of a forward camera the parallax that one step leaves to few of them.
  std::vector<std::int64_t> frames = {step(candidate, -1), candidate, step(candidate, 1)};
  if (metric) {
    const std::int64_t a = step(frames[0], -1), b = step(frames[2], 1);
    frames = {step(a, -1), a, frames[0], candidate, frames[2], b, step(b, 1)};
  }
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  internal::RayIntersection where;
  // With odometry: the query camera in the odometry's frame (the weighted refinement, what a back
  // end gets) and its covariance.
  internal::CameraPose metric_pose;
  internal::PoseCovariance query_covariance = internal::PoseCovariance::Zero();
  // The old path near the query: (frame, centre in the localisation frame).
  std::vector<std::pair<std::int64_t, Eigen::Vector3d>> path;
  if (metric) {
    frames.erase(std::remove_if(frames.begin(), frames.end(), [&](std::int64_t f) { return !has_odometry(f); }), frames.end());
    where = LocaliseByStructure(query, features, frames, r, &metric_pose, &query_covariance);
    where.query = flat(where.query);
    for (std::int64_t f = std::max<std::int64_t>(0, frames.front() - kPathSearchFrames);
         f <= std::min<std::int64_t>(last, frames.back() + kPathSearchFrames); ++f)
      if (has_odometry(f)) path.emplace_back(f, flat(centre_of(f)));
  } else {
    where = LocaliseByRays(query, features, frames, flat, r, &path);
  }
  internal::NearestOnPath nearest;
  if (where.localised) nearest = internal::NearestOldFrame(path, where.query);
  r->localisation_views = where.views_used;
  if (!where.localised) {
    r->status = DetectionStatus::kNotLocalised;
    return;
  }
  r->localisation_metric = metric;
  r->loop_distance = nearest.frame_distance;
  r->path_offset = nearest.path_distance;
  // The match is the nearest old frame, with the full pose for the back end; when that frame does
  // not verify, the candidate stays the match, at its own distance from the query.
  const std::int64_t match = nearest.frame;
  if (match != r->candidate) {
    GeometricVerificationResult v = VerifyAgainst(features, query.groups, static_cast<FrameId>(match), PoseMode::kFull);
    ++r->candidates_verified;
    if (v.verified) {
      r->candidate = match;
      r->verification = std::move(v);
      r->score = index->ScoreAdded(query, static_cast<FrameId>(match));
      r->nss = r->expected_score > 0 ? r->score / r->expected_score : r->score;
    } else {
      for (const auto& [f, centre] : path)
        if (f == r->candidate) r->loop_distance = (where.query - centre).norm();
    }
  }
  if (metric) {  // relative to the candidate (the match) by its odometry pose
    const internal::CameraPose c = PoseOf(*odometry[static_cast<std::size_t>(r->candidate)]);
    r->has_metric_pose = true;
    r->metric_rotation = c.rotation.transpose() * metric_pose.rotation;
    r->metric_translation = c.rotation.transpose() * (metric_pose.centre - c.centre);
    // The rotation's perturbation is in the query camera's axes either way; the centre's turns
    // from the odometry's axes into the candidate camera's (its odometry pose taken as exact).
    Eigen::Matrix<double, 6, 6> to_candidate = Eigen::Matrix<double, 6, 6>::Identity();
    to_candidate.bottomRightCorner<3, 3>() = c.rotation.transpose();
    const Eigen::Matrix<double, 6, 6> turned = to_candidate * query_covariance * to_candidate.transpose();
    r->metric_covariance = 0.5 * (turned + turned.transpose());  // exactly symmetric, as a covariance is
  }
  if (metric && r->loop_distance > options.max_loop_distance_m) {
    r->status = DetectionStatus::kTooFar;
    return;
  }
  r->status = DetectionStatus::kLoop;
  r->match = r->candidate;
}

}  // namespace loopdetect
