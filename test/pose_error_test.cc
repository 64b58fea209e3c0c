// The error of a loop's relative pose against hand-made ground-truth poses whose answer is known
// by construction: the reported pose is the true one turned by a chosen angle.
#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "loopdetect/pose_error.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::ThrowsWith;

constexpr double kPi = 3.14159265358979323846;
double Rad(double degrees) { return degrees * kPi / 180.0; }

Eigen::Matrix3d Turn(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(Rad(degrees), axis.normalized()).toRotationMatrix();
}

Frame Posed(double t, const Eigen::Matrix3d& camera_to_world, const Eigen::Vector3d& centre) {
  Frame f;
  f.timestamp_s = t;
  f.has_position = true;
  f.position = centre;
  f.has_orientation = true;
  f.orientation = Eigen::Quaterniond(camera_to_world);
  return f;
}

// The old (match) camera: yawed 20 degrees about its y axis (KITTI: y down), somewhere.
const Eigen::Matrix3d kMatchRotation = Turn(20.0, Eigen::Vector3d::UnitY());
const Eigen::Vector3d kMatchCentre(1.0, 2.0, 3.0);

// A query camera yawed 30 degrees further, its centre at `offset` in the match camera's frame:
// then R_gt = Turn(30, y) and t_gt = offset, by construction.
Frame QueryAt(double t, const Eigen::Vector3d& offset) {
  return Posed(t, kMatchRotation * Turn(30.0, Eigen::Vector3d::UnitY()), kMatchCentre + kMatchRotation * offset);
}

// The reported pose: R_gt turned by `rotation_error_deg` about an oblique axis, t_gt (3, 0, 4)
// turned by `translation_error_deg` about y (perpendicular to it), scaled to unit length.
LoopRelativePose Reported(int query, int match, double rotation_error_deg, double translation_error_deg) {
  LoopRelativePose p;
  p.query = query;
  p.match = match;
  p.has_pose = true;
  p.rotation = Turn(rotation_error_deg, {1.0, 1.0, 0.0}) * Turn(30.0, Eigen::Vector3d::UnitY());
  p.translation = Turn(translation_error_deg, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(0.6, 0.0, 0.8);
  return p;
}

TEST(PoseError, KnownRotationAndTranslationDirectionErrors) {
  const Frame match = Posed(0.0, kMatchRotation, kMatchCentre);
  const Frame query = QueryAt(30.0, {3.0, 0.0, 4.0});
  const auto exact = LoopPoseError(Reported(1, 0, 0.0, 0.0), query, match);
  ASSERT_TRUE(exact.has_value());
  EXPECT_NEAR(exact->rotation_deg, 0.0, 1e-6);  // atan2 keeps the tiny angle of rounding tiny
  ASSERT_TRUE(exact->translation_direction_deg.has_value());
  EXPECT_NEAR(*exact->translation_direction_deg, 0.0, 1e-6);

  const auto e = LoopPoseError(Reported(1, 0, 10.0, 25.0), query, match);
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->rotation_deg, 10.0, 1e-9);
  EXPECT_NEAR(*e->translation_direction_deg, 25.0, 1e-9);

  // The length of t does not matter; a reversed t is 180 degrees off.
  LoopRelativePose scaled = Reported(1, 0, 10.0, 25.0);
  scaled.translation *= 7.0;
  EXPECT_NEAR(*LoopPoseError(scaled, query, match)->translation_direction_deg, 25.0, 1e-9);
  LoopRelativePose reversed = Reported(1, 0, 0.0, 0.0);
  reversed.translation = -reversed.translation;
  EXPECT_NEAR(*LoopPoseError(reversed, query, match)->translation_direction_deg, 180.0, 1e-9);
  // A 10 degree yaw error about the camera's own y axis, the error of a heading.
  LoopRelativePose yawed = Reported(1, 0, 0.0, 0.0);
  yawed.rotation = Turn(40.0, Eigen::Vector3d::UnitY());
  EXPECT_NEAR(LoopPoseError(yawed, query, match)->rotation_deg, 10.0, 1e-9);
}

TEST(PoseError, UndefinedParts) {
  const Frame match = Posed(0.0, kMatchRotation, kMatchCentre);
  // Same centre: the rotation is scored, the translation direction is undefined.
  const auto same_place = LoopPoseError(Reported(1, 0, 10.0, 0.0), QueryAt(30.0, Eigen::Vector3d::Zero()), match);
  ASSERT_TRUE(same_place.has_value());
  EXPECT_NEAR(same_place->rotation_deg, 10.0, 1e-9);
  EXPECT_FALSE(same_place->translation_direction_deg.has_value());
  // 2e-6 m apart is a direction.
  EXPECT_TRUE(LoopPoseError(Reported(1, 0, 0.0, 0.0), QueryAt(30.0, {1.2e-6, 0.0, 1.6e-6}), match)
                  ->translation_direction_deg.has_value());
  // No pose, or a frame without its orientation or position: nothing to score.
  LoopRelativePose none = Reported(1, 0, 10.0, 0.0);
  none.has_pose = false;
  const Frame query = QueryAt(30.0, {3.0, 0.0, 4.0});
  EXPECT_FALSE(LoopPoseError(none, query, match).has_value());
  Frame unoriented = query;
  unoriented.has_orientation = false;
  EXPECT_FALSE(LoopPoseError(Reported(1, 0, 10.0, 0.0), unoriented, match).has_value());
  Frame unplaced = match;
  unplaced.has_position = false;
  EXPECT_FALSE(LoopPoseError(Reported(1, 0, 10.0, 0.0), query, unplaced).has_value());
  // A pose that is no pose is an error.
  LoopRelativePose zero = Reported(1, 0, 0.0, 0.0);
  zero.translation.setZero();
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { LoopPoseError(zero, query, match); }, {"loop 1 -> 0", "zero"}));
  LoopRelativePose nan = Reported(1, 0, 0.0, 0.0);
  nan.rotation(1, 2) = std::nan("");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { LoopPoseError(nan, query, match); }, {"loop 1 -> 0", "not finite"}));
}

// The metric pose (odometry scale): t_gt is the query centre in the match camera's frame with its
// length, here (3, 0, 4) m; a reported t of (3, 0.5, 4.6) is sqrt(0.25 + 0.36) = 0.781 m off.
TEST(PoseError, MetricTranslationInMetres) {
  const Frame match = Posed(0.0, kMatchRotation, kMatchCentre);
  const Frame query = QueryAt(30.0, {3.0, 0.0, 4.0});
  LoopRelativePose loop = Reported(1, 0, 0.0, 0.0);
  EXPECT_FALSE(LoopMetricPoseError(loop, query, match).has_value());  // no metric pose
  loop.has_metric_pose = true;
  loop.metric_rotation = Turn(5.0, {0.0, 0.0, 1.0}) * Turn(30.0, Eigen::Vector3d::UnitY());
  loop.metric_translation = Eigen::Vector3d(3.0, 0.5, 4.6);
  loop.has_pose = false;  // scored without the five-point pose as well
  const auto e = LoopMetricPoseError(loop, query, match);
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->translation_m, std::sqrt(0.61), 1e-9);
  EXPECT_NEAR(e->rotation_deg, 5.0, 1e-9);
  // The unit direction of the right place is 4 m off: the length is scored, not only the direction.
  loop.metric_translation = Eigen::Vector3d(0.6, 0.0, 0.8);
  EXPECT_NEAR(LoopMetricPoseError(loop, query, match)->translation_m, 4.0, 1e-9);
  Frame unoriented = query;
  unoriented.has_orientation = false;
  EXPECT_FALSE(LoopMetricPoseError(loop, unoriented, match).has_value());
  loop.metric_translation.x() = std::nan("");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { LoopMetricPoseError(loop, query, match); }, {"loop 1 -> 0", "metric pose"}));

  // Summaries over loops 2 (TP, 0.5 m off), 3 (TP, 1.5 m, no five-point pose), 4 (FP, 3 m), 5 (TP
  // without a metric pose): TP median 1.0, p90 0.5 + 0.9 (1.5 - 0.5) = 1.4; all {0.5, 1.5, 3}: median 1.5, p90 at
  // rank 1.8: 1.5 + 0.8 (3 - 1.5) = 2.7.
  std::vector<Frame> frames = {match, Posed(1.0, kMatchRotation, kMatchCentre + Eigen::Vector3d(100.0, 0.0, 0.0)),
                               QueryAt(30.0, {1.2, 0.0, 1.6}), QueryAt(31.0, {1.2, 0.0, 1.6}), QueryAt(32.0, {3.0, 0.0, 4.0}),
                               QueryAt(33.0, {1.2, 0.0, 1.6})};
  for (std::size_t k = 0; k < frames.size(); ++k) frames[k].index = static_cast<int>(k);
  const GroundTruth gt = GroundTruth::FromPositions(frames, GroundTruthOptions{});
  ASSERT_TRUE(gt.IsTrueLoop(3, 0));
  ASSERT_FALSE(gt.IsTrueLoop(4, 0));
  auto metric = [](int query, const Eigen::Vector3d& t, bool with_pose = true) {
    LoopRelativePose p = Reported(query, 0, 0.0, 0.0);
    p.has_pose = with_pose;
    p.has_metric_pose = true;
    p.metric_rotation = p.rotation;
    p.metric_translation = t;
    return p;
  };
  const LoopPoseEvaluation s = EvaluateLoopPoses(
      {metric(2, {1.2, 0.5, 1.6}), metric(3, {1.2, 0.0, 3.1}, false), metric(4, {6.0, 0.0, 4.0}), Reported(5, 0, 0.0, 0.0)}, frames, gt);
  EXPECT_EQ(s.true_loops.loops_with_pose, 2);  // loop 3's metric pose counts without a five-point one
  EXPECT_EQ(s.true_loops.loops_with_metric_pose, 2);
  EXPECT_EQ(s.true_loops.metric_translation_m.count, 2);
  EXPECT_NEAR(s.true_loops.metric_translation_m.median_m, 1.0, 1e-9);
  EXPECT_NEAR(s.true_loops.metric_translation_m.p90_m, 1.4, 1e-9);
  EXPECT_NEAR(s.true_loops.metric_rotation_deg.median_deg, 0.0, 1e-6);
  EXPECT_EQ(s.all_loops.loops_with_metric_pose, 3);
  EXPECT_NEAR(s.all_loops.metric_translation_m.median_m, 1.5, 1e-9);
  EXPECT_NEAR(s.all_loops.metric_translation_m.p90_m, 2.7, 1e-9);
}

// The metric pose's normalised error e^T C^-1 e, by hand. R_metric = R_gt Exp(d) with d 2 degrees
// about z gives the rotation part e_r = -d; t = (3, 0.5, 4.6) against t_gt = (3, 0, 4) gives
// e_t = (0, -0.5, -0.6). Diagonal C with sigmas 1 degree and (0.5, 0.25, 0.3) m: 2^2 + 2^2 + 2^2
// = 12. With y and z correlated, C_yz = [[0.0625, 0.06], [0.06, 0.09]] (det 0.002025):
// 4 + (0.09 0.25 - 2 0.06 0.3 + 0.0625 0.36) / 0.002025 = 4 + 4.444.
TEST(PoseError, MetricNormalisedErrorUnderTheLoopsCovariance) {
  const Frame match = Posed(0.0, kMatchRotation, kMatchCentre);
  const Frame query = QueryAt(30.0, {3.0, 0.0, 4.0});
  LoopRelativePose loop = Reported(1, 0, 0.0, 0.0);
  loop.has_metric_pose = true;
  loop.metric_rotation = Turn(30.0, Eigen::Vector3d::UnitY()) * Turn(2.0, Eigen::Vector3d::UnitZ());
  loop.metric_translation = Eigen::Vector3d(3.0, 0.5, 4.6);
  EXPECT_FALSE(LoopMetricPoseError(loop, query, match)->normalised_error.has_value());  // no covariance
  Eigen::Matrix<double, 6, 1> sigmas;
  sigmas << Rad(1.0), Rad(1.0), Rad(1.0), 0.5, 0.25, 0.3;
  loop.metric_covariance = sigmas.cwiseAbs2().asDiagonal();
  ASSERT_TRUE(LoopMetricPoseError(loop, query, match)->normalised_error.has_value());
  EXPECT_NEAR(*LoopMetricPoseError(loop, query, match)->normalised_error, 12.0, 1e-6);
  LoopRelativePose correlated = loop;
  correlated.metric_covariance(4, 5) = correlated.metric_covariance(5, 4) = 0.06;
  correlated.metric_covariance(5, 5) = 0.09;
  EXPECT_NEAR(*LoopMetricPoseError(correlated, query, match)->normalised_error, 4.0 + 0.009 / 0.002025, 1e-6);
  LoopRelativePose indefinite = loop;
  indefinite.metric_covariance(3, 3) = -0.25;
  EXPECT_FALSE(LoopMetricPoseError(indefinite, query, match)->normalised_error.has_value());

  // Summary over loops 2 (12), 3 (8.444) and 4 (no covariance), all true loops: median of the two,
  // both within 12.59, the 95 % point of chi-square with 6 degrees of freedom; a loop at 16
  // (sigma_y 0.5 / sqrt(8)) is outside.
  std::vector<Frame> frames = {match, Posed(1.0, kMatchRotation, kMatchCentre + Eigen::Vector3d(100.0, 0.0, 0.0)),
                               QueryAt(30.0, {3.0, 0.0, 4.0}), QueryAt(31.0, {3.0, 0.0, 4.0}), QueryAt(32.0, {3.0, 0.0, 4.0}),
                               QueryAt(33.0, {3.0, 0.0, 4.0})};
  for (std::size_t k = 0; k < frames.size(); ++k) frames[k].index = static_cast<int>(k);
  GroundTruthOptions options;
  options.radius_m = 6.0;
  const GroundTruth gt = GroundTruth::FromPositions(frames, options);
  ASSERT_TRUE(gt.IsTrueLoop(2, 0));
  auto numbered = [](LoopRelativePose p, int query) {
    p.query = query;
    return p;
  };
  LoopRelativePose none = loop, outside = loop;
  none.metric_covariance.setZero();
  outside.metric_covariance(4, 4) = 0.25 * 0.25 / 2.0;  // e_y: 2 -> 8 (squared), 12 -> 16
  const LoopPoseEvaluation two =
      EvaluateLoopPoses({numbered(loop, 2), numbered(correlated, 3), numbered(none, 4)}, frames, gt);
  EXPECT_EQ(two.true_loops.metric_covariance.count, 2);
  EXPECT_NEAR(two.true_loops.metric_covariance.median, 0.5 * (12.0 + 4.0 + 0.009 / 0.002025), 1e-6);
  EXPECT_DOUBLE_EQ(two.true_loops.metric_covariance.within_95, 1.0);
  const LoopPoseEvaluation four =
      EvaluateLoopPoses({numbered(loop, 2), numbered(correlated, 3), numbered(none, 4), numbered(outside, 5)}, frames, gt);
  EXPECT_EQ(four.true_loops.metric_covariance.count, 3);
  EXPECT_NEAR(four.true_loops.metric_covariance.median, 12.0, 1e-6);
  EXPECT_NEAR(four.true_loops.metric_covariance.within_95, 2.0 / 3.0, 1e-12);
}

// Frame 0 is the old camera, frame 1 is 100 m away 1 s later (so later frames are eligible with
// frame 0), frames 2.. come back 30 s on: true loops within 4 m of frame 0, false ones beyond.
TEST(PoseError, MedianAndP90OverTrueAndAllLoops) {
  std::vector<Frame> frames = {Posed(0.0, kMatchRotation, kMatchCentre),
                               Posed(1.0, kMatchRotation, kMatchCentre + Eigen::Vector3d(100.0, 0.0, 0.0))};
  const Eigen::Vector3d near(1.2, 0.0, 1.6);  // 2 m: a true loop, t_gt along (3, 0, 4)
  const Eigen::Vector3d far(3.0, 0.0, 4.0);   // 5 m: a false loop
  frames.push_back(QueryAt(30.0, near));      // 2: TP, errors 1 / 5 degrees
  frames.push_back(QueryAt(31.0, near));      // 3: TP, 2 / 10
  frames.push_back(QueryAt(32.0, far));       // 4: FP, 10 / 40
  frames.push_back(QueryAt(33.0, near));      // 5: TP without a pose
  frames.push_back(QueryAt(34.0, near));      // 6: TP, 3 / 15
  frames.push_back(QueryAt(35.0, Eigen::Vector3d::Zero()));  // 7: TP at frame 0's centre, 4 / -
  frames.push_back(QueryAt(36.0, near));      // 8: TP, no ground-truth orientation
  frames.back().has_orientation = false;
  for (std::size_t k = 0; k < frames.size(); ++k) frames[k].index = static_cast<int>(k);
  const GroundTruth gt = GroundTruth::FromPositions(frames, GroundTruthOptions{});
  ASSERT_TRUE(gt.IsTrueLoop(2, 0));
  ASSERT_FALSE(gt.IsTrueLoop(4, 0));
  ASSERT_TRUE(gt.IsEligible(4, 0));

  LoopRelativePose without = Reported(5, 0, 0.0, 0.0);
  without.has_pose = false;
  const std::vector<LoopRelativePose> loops = {Reported(2, 0, 1.0, 5.0),   Reported(3, 0, 2.0, 10.0),
                                               Reported(4, 0, 10.0, 40.0), without,
                                               Reported(6, 0, 3.0, 15.0),  Reported(7, 0, 4.0, 0.0),
                                               Reported(8, 0, 50.0, 50.0)};
  const LoopPoseEvaluation e = EvaluateLoopPoses(loops, frames, gt);
  // TP: rotation {1, 2, 3, 4}: median 2.5, p90 at rank 0.9 * 3 = 2.7: 3 + 0.7 (4 - 3) = 3.7;
  // translation {5, 10, 15}: median 10, p90 at rank 1.8: 10 + 0.8 (15 - 10) = 14.
  EXPECT_EQ(e.true_loops.loops, 6);
  EXPECT_EQ(e.true_loops.loops_with_pose, 5);
  EXPECT_EQ(e.true_loops.rotation_deg.count, 4);
  EXPECT_NEAR(e.true_loops.rotation_deg.median_deg, 2.5, 1e-9);
  EXPECT_NEAR(e.true_loops.rotation_deg.p90_deg, 3.7, 1e-9);
  EXPECT_EQ(e.true_loops.translation_direction_deg.count, 3);
  EXPECT_NEAR(e.true_loops.translation_direction_deg.median_deg, 10.0, 1e-9);
  EXPECT_NEAR(e.true_loops.translation_direction_deg.p90_deg, 14.0, 1e-9);
  // All: rotation {1, 2, 3, 4, 10}: median 3, p90 at rank 3.6: 4 + 0.6 (10 - 4) = 7.6;
  // translation {5, 10, 15, 40}: median 12.5, p90 at rank 2.7: 15 + 0.7 (40 - 15) = 32.5.
  EXPECT_EQ(e.all_loops.loops, 7);
  EXPECT_EQ(e.all_loops.loops_with_pose, 6);
  EXPECT_EQ(e.all_loops.rotation_deg.count, 5);
  EXPECT_NEAR(e.all_loops.rotation_deg.median_deg, 3.0, 1e-9);
  EXPECT_NEAR(e.all_loops.rotation_deg.p90_deg, 7.6, 1e-9);
  EXPECT_EQ(e.all_loops.translation_direction_deg.count, 4);
  EXPECT_NEAR(e.all_loops.translation_direction_deg.median_deg, 12.5, 1e-9);
  EXPECT_NEAR(e.all_loops.translation_direction_deg.p90_deg, 32.5, 1e-9);

  // Nothing to summarise: counts 0, statistics 0.
  const LoopPoseEvaluation empty = EvaluateLoopPoses({}, frames, gt);
  EXPECT_EQ(empty.all_loops.loops, 0);
  EXPECT_EQ(empty.all_loops.rotation_deg.count, 0);
  EXPECT_EQ(empty.all_loops.rotation_deg.median_deg, 0.0);
  EXPECT_EQ(empty.true_loops.translation_direction_deg.p90_deg, 0.0);

  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { EvaluateLoopPoses({Reported(9, 0, 0.0, 0.0)}, frames, gt); },
                                               {"loop 9 -> 0", "outside 0..8"}));
}

}  // namespace
}  // namespace loopdetect
