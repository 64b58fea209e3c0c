// The position-on-old-path model (detector/path_localisation.h) on synthetic geometry with exact
// answers: an old path along z (one frame per metre, x = 0, ground plane y = 0) and queries in a
// parallel lane, on a road that parts from it, past a crossing and on the path itself.
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "loopdetect/detector/path_localisation.h"

namespace loopdetect::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d OldCentre(int frame) { return {0.0, 0.0, static_cast<double>(frame)}; }

// Exact view of `query` from old frame `frame`, its bearing turned by `yaw_error_deg` about y.
OldView ViewOf(int frame, const Eigen::Vector3d& query, double yaw_error_deg = 0.0) {
  OldView v;
  v.frame = frame;
  v.centre = OldCentre(frame);
  const double a = yaw_error_deg * kPi / 180.0;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
  v.bearing = (turn * (query - v.centre)).normalized();
  return v;
}

std::vector<std::pair<std::int64_t, Eigen::Vector3d>> OldPath(int first, int last) {
  std::vector<std::pair<std::int64_t, Eigen::Vector3d>> path;
  for (int f = first; f <= last; ++f) path.emplace_back(f, OldCentre(f));
  return path;
}

PathPrior Unbracketed(const std::vector<OldView>& views) {
  PathPrior p;
  for (const OldView& v : views) p.centre += v.centre / static_cast<double>(views.size());
  return p;
}

TEST(PathLocalisation, ParallelLaneThreeAndFiveMetresBeside) {
  for (const double offset : {3.0, 5.0}) {
    const Eigen::Vector3d query(offset, 0.0, 10.0);
    const std::vector<OldView> views = {ViewOf(8, query), ViewOf(10, query), ViewOf(12, query)};
    const RayIntersection r = IntersectRays(views, 5.0, Unbracketed(views));
    ASSERT_TRUE(r.localised) << offset;
    EXPECT_EQ(r.views_used, 3);
    EXPECT_NEAR((r.query - query).norm(), 0.0, 1e-5) << offset;  // only the 1e-7 prior moves it
    const NearestOnPath n = NearestOldFrame(OldPath(0, 20), r.query);
    EXPECT_EQ(n.frame, 10);
    EXPECT_NEAR(n.frame_distance, offset, 1e-5);
    EXPECT_NEAR(n.path_distance, offset, 1e-5);
  }
}

TEST(PathLocalisation, RoadThatPartsAtTenDegrees) {
  // The new road leaves the old one at frame 10 at 10 degrees; the query is 15 m along it:
  // (15 sin 10, 0, 10 + 15 cos 10) = (2.6047, 0, 24.7721). Nearest old frame 25, 2.6146 m away
  // (hand-computed: hypot(2.6047, 0.2279)); 2.6047 m from the old path.
  const double a = 10.0 * kPi / 180.0;
  const Eigen::Vector3d query(15.0 * std::sin(a), 0.0, 10.0 + 15.0 * std::cos(a));
  const std::vector<OldView> views = {ViewOf(22, query), ViewOf(25, query), ViewOf(28, query)};
  const RayIntersection r = IntersectRays(views, 5.0, Unbracketed(views));
  ASSERT_TRUE(r.localised);
  EXPECT_NEAR((r.query - query).norm(), 0.0, 1e-5);
  const NearestOnPath n = NearestOldFrame(OldPath(0, 40), r.query);
  EXPECT_EQ(n.frame, 25);
  EXPECT_NEAR(n.frame_distance, 2.6146, 1e-4);
  EXPECT_NEAR(n.path_distance, 2.6047, 1e-4);
}

TEST(PathLocalisation, PastACrossing) {
  // The query drives across the old path at frame 10 and is 6 m past it.
  const Eigen::Vector3d query(6.0, 0.0, 10.0);
  const std::vector<OldView> views = {ViewOf(7, query), ViewOf(10, query), ViewOf(13, query)};
  const RayIntersection r = IntersectRays(views, 5.0, Unbracketed(views));
  ASSERT_TRUE(r.localised);
  const NearestOnPath n = NearestOldFrame(OldPath(0, 20), r.query);
  EXPECT_EQ(n.frame, 10);
  EXPECT_NEAR(n.frame_distance, 6.0, 1e-5);
}

TEST(PathLocalisation, OnThePathOnlyABracketLocalises) {
  // Query on the old path at z = 10.4: every ray runs along the path. Frame 8 sees it ahead,
  // frame 12 behind: the bracket's middle is z = 10 and the offset is 0.
  const Eigen::Vector3d query(0.0, 0.0, 10.4);
  const std::vector<OldView> views = {ViewOf(8, query), ViewOf(12, query)};
  PathPrior bracket;
  bracket.centre = OldCentre(10);
  bracket.along = Eigen::Vector3d::UnitZ();
  bracket.bracketed = true;
  const RayIntersection r = IntersectRays(views, 5.0, bracket);
  ASSERT_TRUE(r.localised);
  EXPECT_NEAR(r.query.x(), 0.0, 1e-12);
  EXPECT_NEAR(r.query.z(), 10.0, 1e-9);
  // Both old cameras behind it see it ahead: along the rays the position is not determined.
  const std::vector<OldView> behind = {ViewOf(6, query), ViewOf(8, query)};
  EXPECT_FALSE(IntersectRays(behind, 5.0, Unbracketed(behind)).localised);
}

TEST(PathLocalisation, AWrongBearingIsLeftOut) {
  // A bas-relief misreading: frame 10's bearing is 30 degrees off. The three others agree.
  const Eigen::Vector3d query(3.5, 0.0, 11.0);
  const std::vector<OldView> views = {ViewOf(7, query), ViewOf(9, query), ViewOf(10, query, 30.0), ViewOf(13, query)};
  const RayIntersection r = IntersectRays(views, 5.0, Unbracketed(views));
  ASSERT_TRUE(r.localised);
  EXPECT_EQ(r.views_used, 3);
  EXPECT_NEAR((r.query - query).norm(), 0.0, 1e-5);
  // With the wrong bearing counted (a 40-degree tolerance) the answer moves away.
  const RayIntersection loose = IntersectRays(views, 40.0, Unbracketed(views));
  EXPECT_EQ(loose.views_used, 4);
  EXPECT_GT((loose.query - query).norm(), 0.2);
}

TEST(PathLocalisation, OneDegreeBearingErrorsMoveTheQueryLittle) {
  // Errors of +-1 degree on views 4 m apart, query 4 m beside: the position moves by about
  // 4 m * tan(1 deg) / sin(ray angle) < 0.25 m.
  const Eigen::Vector3d query(4.0, 0.0, 10.0);
  const std::vector<OldView> views = {ViewOf(8, query, 1.0), ViewOf(10, query, -1.0), ViewOf(12, query, 1.0)};
  const RayIntersection r = IntersectRays(views, 5.0, Unbracketed(views));
  ASSERT_TRUE(r.localised);
  EXPECT_LT((r.query - query).norm(), 0.25);
  EXPECT_GT((r.query - query).norm(), 0.0);
  EXPECT_LE(r.max_ray_error_deg, 2.0);
}

TEST(PathLocalisation, NearestOldFrameOfThePolyline) {
  // A bend: (0,0,0) -> (0,0,10) -> (10,0,10), frames 0, 1, 2. The point (5, 0, 12) is 2 m from the
  // second segment and sqrt(29) from frame 1, sqrt(29) from frame 2: the first such frame wins.
  const std::vector<std::pair<std::int64_t, Eigen::Vector3d>> path = {
      {0, {0, 0, 0}}, {1, {0, 0, 10}}, {2, {10, 0, 10}}};
  const NearestOnPath n = NearestOldFrame(path, {5.0, 0.0, 12.0});
  EXPECT_EQ(n.frame, 1);
  EXPECT_NEAR(n.frame_distance, std::sqrt(29.0), 1e-12);
  EXPECT_NEAR(n.path_distance, 2.0, 1e-12);
}

}  // namespace
}  // namespace loopdetect::internal
