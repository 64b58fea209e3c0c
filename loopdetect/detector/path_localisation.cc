#include "loopdetect/detector/path_localisation.h"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace loopdetect::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Projector onto the plane orthogonal to the unit `bearing`: |P (x - c)| is the distance of x
// from the line through c.
Eigen::Matrix3d Orthogonal(const Eigen::Vector3d& bearing) {
  return Eigen::Matrix3d::Identity() - bearing * bearing.transpose();
}

// Angle between `bearing` and the direction from `centre` to `point`, degrees; 180 when the point
// is behind the camera's ray, 0 when it coincides with the centre.
double RayError(const OldView& v, const Eigen::Vector3d& point) {
  const Eigen::Vector3d d = point - v.centre;
  const double n = d.norm();
  if (n < 1e-12) return 0.0;
  const double c = std::max(-1.0, std::min(1.0, d.dot(v.bearing) / n));
  return std::acos(c) * 180.0 / kPi;
}

// Weights of the prior against a ray's (1 per ray across it, per m^2): everywhere, 1/5000 of what
// two rays meeting at 2 degrees give along them; along the path when the rays are bracketed, as
// much as rays meeting at about 6 degrees give (rays that meet at a shallow angle outside their
// bracket are parallel within their errors: the bracket holds the query).
constexpr double kPriorWeight = 1e-7;
constexpr double kBracketWeight = 0.01;

// Least-squares point nearest to the rays of `views` selected by `use`, regularised towards
// `prior`; false when the rays are (nearly) parallel and not `bracketed`.
bool Intersect(const std::vector<OldView>& views, const std::vector<bool>& use, double min_angle_deg,
               const PathPrior& prior, Eigen::Vector3d* point) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (!use[i]) continue;
    const Eigen::Matrix3d p = Orthogonal(views[i].bearing);
    a += p;
    b += p * views[i].centre;
  }
  // For two rays at angle g the smallest eigenvalue of a is 1 - |cos g|: below that of
  // min_angle_deg the position along them is not determined.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
  const double s = std::sin(min_angle_deg * kPi / 180.0);
  if (eig.eigenvalues()(0) < 0.5 * s * s && !prior.bracketed) return false;
  Eigen::Matrix3d w = kPriorWeight * Eigen::Matrix3d::Identity();
  if (prior.bracketed) w += kBracketWeight * prior.along * prior.along.transpose();
  a += w;
  b += w * prior.centre;
  *point = a.ldlt().solve(b);
  return point->allFinite();
}

}  // namespace

RayIntersection IntersectRays(const std::vector<OldView>& views, double max_ray_error_deg, const PathPrior& prior) {
  RayIntersection best;
  double best_error = std::numeric_limits<double>::infinity();
  const std::size_t n = views.size();
  auto inliers_of = [&](const Eigen::Vector3d& q, std::vector<bool>* use, double* sum, double* max) {
    int count = 0;
    *sum = 0.0;
    *max = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = RayError(views[i], q);
      (*use)[i] = e <= max_ray_error_deg;
      if ((*use)[i]) {
        ++count;
        *sum += e * e;
        *max = std::max(*max, e);
      }
    }
    return count;
  };
  std::vector<bool> use(n), pair(n), best_use(n);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = a + 1; b < n; ++b) {
      std::fill(pair.begin(), pair.end(), false);
      pair[a] = pair[b] = true;
      Eigen::Vector3d q;
      if (!Intersect(views, pair, 2.0 * max_ray_error_deg, prior, &q)) continue;
      double sum = 0.0, max = 0.0;
      const int count = inliers_of(q, &use, &sum, &max);
      if (count < 2) continue;
      if (count > best.views_used || (count == best.views_used && sum < best_error)) {
        best.localised = true;
        best.query = q;
        best.views_used = count;
        best.max_ray_error_deg = max;
        best_error = sum;
        best_use = use;
      }
    }
  }
  if (!best.localised) return best;
  // Refine over the agreeing rays; keep the refinement only when as many rays still agree.
  Eigen::Vector3d refined;
  if (Intersect(views, best_use, 2.0 * max_ray_error_deg, prior, &refined)) {
    double sum = 0.0, max = 0.0;
    const int count = inliers_of(refined, &use, &sum, &max);
    if (count >= best.views_used) {
      best.query = refined;
      best.views_used = count;
      best.max_ray_error_deg = max;
    }
  }
  return best;
}

NearestOnPath NearestOldFrame(const std::vector<std::pair<std::int64_t, Eigen::Vector3d>>& path,
                              const Eigen::Vector3d& query) {
  NearestOnPath out;
  out.frame_distance = std::numeric_limits<double>::infinity();
  out.path_distance = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < path.size(); ++i) {
    const double d = (query - path[i].second).norm();
    if (d < out.frame_distance) {
      out.frame_distance = d;
      out.frame = path[i].first;
    }
    out.path_distance = std::min(out.path_distance, d);
    if (i + 1 < path.size()) {
      const Eigen::Vector3d a = path[i].second, ab = path[i + 1].second - a;
      const double len2 = ab.squaredNorm();
      if (len2 > 0.0) {
        const double s = std::max(0.0, std::min(1.0, (query - a).dot(ab) / len2));
        out.path_distance = std::min(out.path_distance, (query - (a + s * ab)).norm());
      }
    }
  }
  return out;
}

}  // namespace loopdetect::internal
