// Where is the query camera on the old path? Bearing-only localisation from the old frames that
// verified against the query: each gives the direction from its camera centre to the query's
// (the translation of the relative pose, rotated into a frame the old centres share), and the
// rays meet at the query. Pure geometry, no detector state: tested on exact synthetic scenes.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace loopdetect::internal {

// One old frame that verified against the query with a pose.
struct OldView {
  std::int64_t frame = -1;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();   // old camera centre, localisation frame
  Eigen::Vector3d bearing = Eigen::Vector3d::UnitZ();  // unit direction centre -> query centre, same frame
};

struct RayIntersection {
  // At least two views agree on a position that their rays determine: they meet at an angle of
  // at least twice max_ray_error_deg, or they are parallel but bracket it (see IntersectRays).
  bool localised = false;
  Eigen::Vector3d query = Eigen::Vector3d::Zero();  // estimated query camera centre
  int views_used = 0;                               // views whose ray passes `query` (the inliers)
  double max_ray_error_deg = 0.0;                   // largest angle between an inlier's bearing and its direction to `query`
};


// Robust least-squares intersection of the views' rays: every pair of rays proposes the point
// nearest to both; the proposal that most rays pass within max_ray_error_deg (in front of their
// camera) wins, and is refined over those rays. A wrong bearing (the five-point pose's bas-relief
// ambiguity turns a yaw into a sideways translation) then disagrees with the other rays and is
// left out instead of moving the answer.
// A query on the old path itself is the common case and the degenerate one: every ray runs
// along the path, so the rays fix the offset from it (zero) but not the position along it, except
// that the old cameras that see the query ahead and those that see it behind bracket it. The
// solve is therefore regularised along the path towards the middle of that bracket, and parallel
// rays count as localising only when bracketed.
// Rays meeting at less than twice max_ray_error_deg are parallel within their errors.
struct PathPrior {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // middle of the bracket (or of the views)
  Eigen::Vector3d along = Eigen::Vector3d::UnitZ();  // unit direction of the old path
  bool bracketed = false;  // consecutive views see the query ahead and behind: it lies between them
};
RayIntersection IntersectRays(const std::vector<OldView>& views, double max_ray_error_deg, const PathPrior& prior);

// The old frame nearest to `query` among `path` (frame, centre) pairs, and the distance to the
// old path: the polyline through the centres in frame order (the lateral offset when the query
// lies beside it).
struct NearestOnPath {
  std::int64_t frame = -1;
  double frame_distance = 0.0;  // |query - centre of that frame|
  double path_distance = 0.0;   // distance from query to the polyline
};
NearestOnPath NearestOldFrame(const std::vector<std::pair<std::int64_t, Eigen::Vector3d>>& path,
                              const Eigen::Vector3d& query);

}  // namespace loopdetect::internal
