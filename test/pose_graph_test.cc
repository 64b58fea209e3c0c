// The pose-graph optimiser (pose_graph.h) and the trajectory errors (trajectory_error.h): against
// trajectories whose truth the test made, and ATE / RPE against values computed by hand.
#include "loopdetect/pose_graph.h"

#include <cmath>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "loopdetect/odometry_simulation.h"
#include "loopdetect/trajectory_error.h"

namespace loopdetect {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d Pose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& position) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = rotation;
  pose.translation() = position;
  return pose;
}

Eigen::Matrix3d Yaw(double radians) { return Eigen::AngleAxisd(radians, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

// A level KITTI-style camera (y down, z forward) driving 1.6 laps of a circle of radius 40 m,
// 1 m apart, turning right (about +y), and gently up and down: every axis moves.
constexpr int kLap = 251;  // 2 pi 40 m / 1 m, rounded
std::vector<Eigen::Isometry3d> CircleDrive() {
  std::vector<Eigen::Isometry3d> poses;
  const double radius = 40.0, step = 2 * kPi / kLap;
  for (int k = 0; k < kLap * 16 / 10; ++k) {
    const double a = step * k;
    // Heading a about +y: forward (0, 0, 1) turns to (sin a, 0, cos a); the centre stays on the circle.
    const Eigen::Vector3d position(radius * (1 - std::cos(a)), 0.5 * std::sin(3 * a), radius * std::sin(a));
    poses.push_back(Pose(Yaw(a), position));
  }
  return poses;
}

// The exact loop a perfect verifier would report for query q and match m (unit direction).
LoopRelativePose ExactLoop(const std::vector<Eigen::Isometry3d>& truth, int q, int m) {
  LoopRelativePose loop;
  loop.query = q;
  loop.match = m;
  loop.has_pose = true;
  const Eigen::Matrix3d rm = truth[static_cast<std::size_t>(m)].linear();
  loop.rotation = rm.transpose() * truth[static_cast<std::size_t>(q)].linear();
  loop.translation = (rm.transpose() * (truth[static_cast<std::size_t>(q)].translation() - truth[static_cast<std::size_t>(m)].translation())).normalized();
  return loop;
}

// Every 5th frame of the second lap against the frame of the first lap 2 m further on (the old
// camera 2 m ahead: a well-defined direction).
std::vector<LoopRelativePose> ExactLoops(const std::vector<Eigen::Isometry3d>& truth) {
  std::vector<LoopRelativePose> loops;
  for (int q = kLap + 10; q < static_cast<int>(truth.size()); q += 5) loops.push_back(ExactLoop(truth, q, q - kLap + 2));
  return loops;
}

// Odometry with a strong heading bias and no scale error (a monocular loop cannot see scale, so a
// scale error would stay; see ScaleErrorStaysAndSim3SeesIt).
std::vector<Eigen::Isometry3d> DriftingOdometry(const std::vector<Eigen::Isometry3d>& truth) {
  OdometrySimulationOptions options;
  options.seed = 7;
  OdometryBiases biases;
  biases.scale_factor = 1.0;
  biases.heading_bias_deg_per_m = 0.05;  // 20 degrees over the drive
  return SimulateOdometry(truth, options, biases);
}

// Exact loops deserve tight sigmas (the defaults are for the verifier's measured errors).
PoseGraphOptions ExactLoopOptions() {
  PoseGraphOptions options;
  options.loop_rotation_sigma_deg = 0.05;
  options.loop_direction_sigma_deg = 1.0;
  return options;
}

TEST(PoseGraphTest, RecoversTheTrajectoryFromDriftAndExactLoops) {
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  const std::vector<Eigen::Isometry3d> odometry = DriftingOdometry(truth);
  const double before = ComputeAbsoluteTrajectoryError(truth, odometry).rmse_m;
  ASSERT_GT(before, 3.0);  // the drift the loops must remove
  const std::vector<LoopRelativePose> loops = ExactLoops(truth);
  const PoseGraphResult result = OptimizePoseGraph(odometry, loops, ExactLoopOptions());
  const double after = ComputeAbsoluteTrajectoryError(truth, result.poses).rmse_m;
  EXPECT_LT(after, 0.15) << "before " << before;
  EXPECT_EQ(result.num_poses, static_cast<int>(truth.size()));
  EXPECT_EQ(result.num_odometry_constraints, static_cast<int>(truth.size()) - 1);
  EXPECT_EQ(result.loops_given, static_cast<int>(loops.size()));
  EXPECT_EQ(result.loops_used, static_cast<int>(loops.size()));
  EXPECT_EQ(result.loops_outliers, 0);
  EXPECT_GE(result.solves, 1);
  EXPECT_GT(result.iterations, 0);
  EXPECT_LT(result.final_cost, result.initial_cost);
  ASSERT_EQ(result.loops.size(), loops.size());
  for (const PoseGraphLoopOutcome& loop : result.loops) {
    EXPECT_TRUE(loop.used);
    EXPECT_LT(loop.rotation_error_after_deg, 0.2);
    EXPECT_LT(loop.rotation_error_after_deg, loop.rotation_error_before_deg);
  }
  // The first pose is the gauge: unchanged.
  EXPECT_LT((result.poses[0].matrix() - odometry[0].matrix()).norm(), 1e-12);
}

TEST(PoseGraphTest, OneFalseLoopIsFlaggedAndDoesNotWreckTheMap) {
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  const std::vector<Eigen::Isometry3d> odometry = DriftingOdometry(truth);
  std::vector<LoopRelativePose> loops = ExactLoops(truth);
  const double clean = ComputeAbsoluteTrajectoryError(truth, OptimizePoseGraph(odometry, loops, ExactLoopOptions()).poses).rmse_m;
  // A wrong loop across the circle (frames 80 m apart): "same heading, the old camera straight ahead".
  LoopRelativePose wrong;
  wrong.query = kLap + 100;
  wrong.match = kLap + 100 - kLap / 2;
  wrong.has_pose = true;
  wrong.rotation = Eigen::Matrix3d::Identity();
  wrong.translation = Eigen::Vector3d(0, 0, -1);
  ASSERT_GT((truth[static_cast<std::size_t>(wrong.query)].translation() - truth[static_cast<std::size_t>(wrong.match)].translation()).norm(), 70.0);
  loops.push_back(wrong);
  const PoseGraphResult robust = OptimizePoseGraph(odometry, loops, ExactLoopOptions());
  const double with_false = ComputeAbsoluteTrajectoryError(truth, robust.poses).rmse_m;
  EXPECT_LT(with_false, clean + 0.05) << "clean " << clean;
  EXPECT_TRUE(robust.loops.back().outlier);
  EXPECT_EQ(robust.loops_outliers, 1);
  EXPECT_TRUE(robust.reoptimised);
  // Without the robust loss and the second solve the same loop bends the map: the loss is what
  // saves it (so the check above can fail).
  PoseGraphOptions plain = ExactLoopOptions();
  plain.loop_loss = PoseGraphLoss::kNone;
  plain.reoptimise_without_outliers = false;
  const double unprotected = ComputeAbsoluteTrajectoryError(truth, OptimizePoseGraph(odometry, loops, plain).poses).rmse_m;
  EXPECT_GT(unprotected, clean + 1.0);
}

TEST(PoseGraphTest, ScaleErrorStaysAndSim3SeesIt) {
  // Loops fix heading drift, not a scale error: a monocular loop has no scale. A 5 % scale error
  // alone stays after the optimisation (SE(3) ATE well above 0) while the Sim(3)-aligned ATE is ~0.
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  OdometrySimulationOptions options;
  options.heading_noise_deg_per_sqrt_m = 0;
  options.translation_noise_m_per_sqrt_m = 0;
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(truth, options, OdometryBiases{1.05, 0.0});
  const PoseGraphResult result = OptimizePoseGraph(odometry, ExactLoops(truth), ExactLoopOptions());
  EXPECT_GT(ComputeAbsoluteTrajectoryError(truth, result.poses, TrajectoryAlignment::kSE3).rmse_m, 0.5);
  EXPECT_LT(ComputeAbsoluteTrajectoryError(truth, result.poses, TrajectoryAlignment::kSim3).rmse_m, 0.05);
}

// The exact loops of ExactLoops (old camera 2 m ahead) with a metric pose as well.
std::vector<LoopRelativePose> MetricLoops(const std::vector<Eigen::Isometry3d>& truth) {
  std::vector<LoopRelativePose> loops = ExactLoops(truth);
  for (LoopRelativePose& loop : loops) {
    const Eigen::Isometry3d& q = truth[static_cast<std::size_t>(loop.query)];
    const Eigen::Isometry3d& m = truth[static_cast<std::size_t>(loop.match)];
    loop.has_metric_pose = true;
    loop.metric_rotation = loop.rotation;
    loop.metric_translation = m.linear().transpose() * (q.translation() - m.translation());
  }
  return loops;
}

// Odometry exact on the first lap and 5 % long from the second lap's start on (wheel slip, a
// changed tyre pressure): the detector's metric poses take their scale from the old frames (the
// first lap, right), so they pin the second lap's positions, while a scale-free loop gives only
// the direction to the old camera and leaves the distance along it to the odometry.
TEST(PoseGraphTest, MetricLoopsHoldAScaleChangeThatScaleFreeOnesLeaveToTheOdometry) {
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  std::vector<Eigen::Isometry3d> odometry = {truth[0]};
  for (std::size_t k = 0; k + 1 < truth.size(); ++k) {
    Eigen::Isometry3d step = truth[k].inverse() * truth[k + 1];
    if (static_cast<int>(k) >= kLap) step.translation() *= 1.05;
    odometry.push_back(odometry.back() * step);
  }
  PoseGraphOptions options = ExactLoopOptions();
  options.loop_metric_rotation_sigma_deg = 0.05;
  options.loop_metric_translation_sigma_m = 0.02;
  const std::vector<LoopRelativePose> loops = MetricLoops(truth);
  const PoseGraphResult metric = OptimizePoseGraph(odometry, loops, options);
  options.use_metric_loops = false;
  const PoseGraphResult free = OptimizePoseGraph(odometry, loops, options);
  const double before = ComputeAbsoluteTrajectoryError(truth, odometry).rmse_m;
  const double ate_metric = ComputeAbsoluteTrajectoryError(truth, metric.poses).rmse_m;
  const double ate_free = ComputeAbsoluteTrajectoryError(truth, free.poses).rmse_m;
  // 1.59 m before; the metric loops hold (within their sigma) where the second lap meets the
  // first, and the map is better by more than 0.1 m for it (measured 0.70 against 0.88 m: both
  // laps share the odometry's weight, so the stretch is split between them, not removed).
  EXPECT_GT(before, 1.0);
  EXPECT_LT(ate_metric, ate_free - 0.1);
  EXPECT_EQ(metric.loops_metric, static_cast<int>(loops.size()));
  EXPECT_EQ(free.loops_metric, 0);
  double worst_before = 0, worst_after = 0;
  for (const PoseGraphLoopOutcome& loop : metric.loops) {
    EXPECT_TRUE(loop.metric);
    worst_before = std::max(worst_before, loop.translation_error_before_m);
    worst_after = std::max(worst_after, loop.translation_error_after_m);
  }
  EXPECT_GT(worst_before, 1.0);
  EXPECT_LT(worst_after, 0.02);
  // A loop with only a metric pose is used when metric loops are, and is without a pose otherwise.
  std::vector<LoopRelativePose> metric_only = {loops.front()};
  metric_only[0].has_pose = false;
  EXPECT_EQ(OptimizePoseGraph(odometry, metric_only, options).loops_without_pose, 1);
  options.use_metric_loops = true;
  EXPECT_EQ(OptimizePoseGraph(odometry, metric_only, options).loops_used, 1);
  metric_only[0].metric_translation.x() = std::nan("");
  EXPECT_THROW(OptimizePoseGraph(odometry, metric_only, options), InvalidArgumentError);
}

TEST(PoseGraphTest, WithoutLoopsTheOdometryIsReturned) {
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  LoopRelativePose no_pose;
  no_pose.query = 300;
  no_pose.match = 50;
  const PoseGraphResult result = OptimizePoseGraph(truth, {no_pose});
  EXPECT_EQ(result.solves, 0);
  EXPECT_EQ(result.loops_without_pose, 1);
  EXPECT_EQ(result.loops_used, 0);
  EXPECT_FALSE(result.loops[0].used);
  ASSERT_EQ(result.poses.size(), truth.size());
  EXPECT_EQ(result.poses[200].matrix(), truth[200].matrix());
}

TEST(PoseGraphTest, BadInputsAreRefused) {
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  PoseGraphOptions bad;
  bad.loop_rotation_sigma_deg = 0;
  bad.outlier_sigmas = -1;
  bad.max_iterations = 0;
  try {
    bad.Check();
    FAIL() << "Check() accepted bad options";
  } catch (const InvalidArgumentError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("loop_rotation_sigma_deg"), std::string::npos) << what;
    EXPECT_NE(what.find("outlier_sigmas"), std::string::npos) << what;
    EXPECT_NE(what.find("max_iterations"), std::string::npos) << what;
  }
  EXPECT_THROW(OptimizePoseGraph({truth[0]}, {}), InvalidArgumentError);
  LoopRelativePose loop = ExactLoop(truth, 300, 50);
  loop.match = static_cast<int>(truth.size());
  EXPECT_THROW(OptimizePoseGraph(truth, {loop}), InvalidArgumentError);
  loop.match = 300;
  EXPECT_THROW(OptimizePoseGraph(truth, {loop}), InvalidArgumentError);  // to itself
  loop = ExactLoop(truth, 300, 50);
  loop.translation.setZero();
  EXPECT_THROW(OptimizePoseGraph(truth, {loop}), InvalidArgumentError);
  EXPECT_EQ(ParsePoseGraphLoss("Cauchy"), PoseGraphLoss::kCauchy);
  EXPECT_THROW(ParsePoseGraphLoss("tukey"), InvalidArgumentError);
}

// ---- ATE / RPE against hand-computed values ----------------------------------------------------

TEST(TrajectoryErrorTest, ARigidlyMovedTrajectoryHasZeroAte) {
  const std::vector<Eigen::Isometry3d> truth = CircleDrive();
  const Eigen::Isometry3d motion = Pose(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                                        Eigen::Vector3d(10, -4, 25));
  std::vector<Eigen::Isometry3d> moved;
  for (const Eigen::Isometry3d& pose : truth) moved.push_back(motion * pose);
  const AbsoluteTrajectoryError ate = ComputeAbsoluteTrajectoryError(truth, moved);
  EXPECT_LT(ate.rmse_m, 1e-9);
  EXPECT_LT(ate.max_m, 1e-9);
  // The alignment found is the inverse motion.
  EXPECT_LT((ate.transform.rotation - motion.linear().transpose()).norm(), 1e-9);
  EXPECT_NEAR(ate.transform.scale, 1.0, 1e-12);
  // Without alignment the same trajectories are far apart.
  EXPECT_GT(ComputeAbsoluteTrajectoryError(truth, moved, TrajectoryAlignment::kNone).rmse_m, 10.0);
  // Relative errors do not see a rigid motion either.
  const RelativeTrajectoryError rpe = ComputeRelativeTrajectoryError(truth, moved, {50.0, 1});
  EXPECT_GT(rpe.num_pairs, 0);
  EXPECT_LT(rpe.translation_rmse_m, 1e-9);
  EXPECT_LT(rpe.rotation_rmse_deg, 1e-6);
}

TEST(TrajectoryErrorTest, HandComputedAte) {
  // Square corners (+-1, 0, +-1); the estimate scaled by 1.1 about the centre. SE(3) alignment
  // cannot undo a scale: the best rotation is the identity, every corner is 0.1 * sqrt(2) off.
  std::vector<Eigen::Isometry3d> truth, estimate;
  for (const auto& xz : {Eigen::Vector2d(1, 1), Eigen::Vector2d(-1, 1), Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1)}) {
    truth.push_back(Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(xz[0], 0, xz[1])));
    estimate.push_back(Pose(Eigen::Matrix3d::Identity(), 1.1 * Eigen::Vector3d(xz[0], 0, xz[1])));
  }
  const AbsoluteTrajectoryError se3 = ComputeAbsoluteTrajectoryError(truth, estimate, TrajectoryAlignment::kSE3);
  EXPECT_NEAR(se3.rmse_m, 0.1 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(se3.median_m, 0.1 * std::sqrt(2.0), 1e-12);
  const AbsoluteTrajectoryError sim3 = ComputeAbsoluteTrajectoryError(truth, estimate, TrajectoryAlignment::kSim3);
  EXPECT_LT(sim3.rmse_m, 1e-12);
  EXPECT_NEAR(sim3.transform.scale, 1 / 1.1, 1e-12);
  // No alignment, a constant offset (0.3, 0.4, 0): every error is 0.5 m. Errors 0, 0, 3, 4 give
  // an RMSE of sqrt(25 / 4) = 2.5, a mean of 1.75 and a median of 1.5.
  std::vector<Eigen::Isometry3d> offset = truth;
  for (auto& pose : offset) pose.translation() += Eigen::Vector3d(0.3, 0.4, 0);
  EXPECT_NEAR(ComputeAbsoluteTrajectoryError(truth, offset, TrajectoryAlignment::kNone).rmse_m, 0.5, 1e-12);
  std::vector<Eigen::Isometry3d> uneven = truth;
  uneven[2].translation() += Eigen::Vector3d(3, 0, 0);
  uneven[3].translation() += Eigen::Vector3d(0, 4, 0);
  const AbsoluteTrajectoryError u = ComputeAbsoluteTrajectoryError(truth, uneven, TrajectoryAlignment::kNone);
  EXPECT_NEAR(u.rmse_m, 2.5, 1e-12);
  EXPECT_NEAR(u.mean_m, 1.75, 1e-12);
  EXPECT_NEAR(u.median_m, 1.5, 1e-12);
  EXPECT_NEAR(u.max_m, 4.0, 1e-12);
}

TEST(TrajectoryErrorTest, HandComputedRpe) {
  // Straight along z, 1 m apart, 201 poses; the estimate 1 % too long. Over 100 m every pair is
  // 1 m short of the estimate: 101 pairs (starts 0..100), 1 m, 1 %, no rotation.
  std::vector<Eigen::Isometry3d> truth, longer, turning;
  for (int k = 0; k <= 200; ++k) {
    truth.push_back(Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, k)));
    longer.push_back(Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.01 * k)));
    turning.push_back(Pose(Yaw(0.01 * k * kPi / 180), Eigen::Vector3d(0, 0, k)));  // 0.01 deg/m of heading
  }
  const RelativeTrajectoryError rpe = ComputeRelativeTrajectoryError(truth, longer, {100.0, 1});
  EXPECT_EQ(rpe.num_pairs, 101);
  EXPECT_NEAR(rpe.translation_rmse_m, 1.0, 1e-9);
  EXPECT_NEAR(rpe.translation_mean_m, 1.0, 1e-9);
  EXPECT_NEAR(rpe.translation_percent, 1.0, 1e-9);
  EXPECT_NEAR(rpe.rotation_rmse_deg, 0.0, 1e-9);
  // Every 10th start: starts 0, 10, ..., 100.
  EXPECT_EQ(ComputeRelativeTrajectoryError(truth, longer, {100.0, 10}).num_pairs, 11);
  // A heading that turns 0.01 deg per metre: 1 degree over every 100 m pair, 0.01 deg/m.
  const RelativeTrajectoryError turn = ComputeRelativeTrajectoryError(truth, turning, {100.0, 1});
  EXPECT_NEAR(turn.rotation_mean_deg, 1.0, 1e-9);
  EXPECT_NEAR(turn.rotation_rmse_deg, 1.0, 1e-9);
  EXPECT_NEAR(turn.rotation_deg_per_m, 0.01, 1e-11);
  // A path shorter than delta has no pair.
  const RelativeTrajectoryError none = ComputeRelativeTrajectoryError(truth, longer, {500.0, 1});
  EXPECT_EQ(none.num_pairs, 0);
  EXPECT_TRUE(std::isnan(none.translation_rmse_m));
  EXPECT_THROW(ComputeRelativeTrajectoryError(truth, longer, {0.0, 1}), InvalidArgumentError);
  EXPECT_THROW(ComputeRelativeTrajectoryError(truth, {truth[0]}, {}), InvalidArgumentError);
}

}  // namespace
}  // namespace loopdetect
