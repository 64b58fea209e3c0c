#include "loopdetect/odometry_simulation.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::ThrowsWith;

constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d Pose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& position) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = rotation;
  pose.translation() = position;
  return pose;
}

// A level KITTI-style camera (y down, z forward) driving straight along world z, `step_m` apart.
std::vector<Eigen::Isometry3d> StraightPath(int steps, double step_m) {
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k <= steps; ++k) poses.push_back(Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, k * step_m)));
  return poses;
}

// A winding, hilly drive with a tilted, rolling camera: every rotation axis is used.
std::vector<Eigen::Isometry3d> WindingPath(int steps) {
  std::vector<Eigen::Isometry3d> poses;
  Eigen::Vector3d position(3.0, -1.0, 2.0);
  for (int k = 0; k <= steps; ++k) {
    const double yaw = 0.02 * k + 0.3 * std::sin(0.05 * k);
    const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(0.05 * std::sin(0.1 * k), Eigen::Vector3d::UnitX()) *
                                      Eigen::AngleAxisd(0.03 * std::cos(0.07 * k), Eigen::Vector3d::UnitZ()))
                                         .toRotationMatrix();
    poses.push_back(Pose(rotation, position));
    position += rotation * Eigen::Vector3d(0.0, 0.02 * std::sin(0.2 * k), 1.0 + 0.5 * std::sin(0.03 * k));
  }
  return poses;
}

OdometrySimulationOptions NoNoise() {
  OdometrySimulationOptions options;
  options.scale_error = 0.0;
  options.heading_drift_deg_per_m = 0.0;
  options.heading_noise_deg_per_sqrt_m = 0.0;
  options.translation_noise_m_per_sqrt_m = 0.0;
  return options;
}

bool SameBytes(const std::vector<Eigen::Isometry3d>& a, const std::vector<Eigen::Isometry3d>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (std::memcmp(a[k].matrix().data(), b[k].matrix().data(), 16 * sizeof(double)) != 0) return false;
  }
  return true;
}

TEST(OdometrySimulation, WithoutNoiseItIsTheTruth) {
  const std::vector<Eigen::Isometry3d> truth = WindingPath(300);
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(truth, NoNoise());
  ASSERT_EQ(odometry.size(), truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k) {
    EXPECT_LT((odometry[k].translation() - truth[k].translation()).norm(), 1e-9) << k;
    EXPECT_LT((odometry[k].linear() - truth[k].linear()).cwiseAbs().maxCoeff(), 1e-12) << k;
  }
  const OdometryDrift drift = MeasureOdometryDrift(truth, odometry);
  EXPECT_LT(drift.final_position_error_m, 1e-9);
  EXPECT_LT(drift.segment_translation_error_percent, 1e-9);
  EXPECT_TRUE(SimulateOdometry({}, OdometrySimulationOptions{}).empty());
}

TEST(OdometrySimulation, PureScaleErrorScalesAStraight100MetrePath) {
  OdometryBiases biases;
  biases.scale_factor = 1.03;
  // 1 m steps and 0.25 m steps (a higher frame rate) end at the same place: 103 m.
  for (const auto& [steps, step_m] : {std::pair<int, double>{100, 1.0}, {400, 0.25}}) {
    const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(StraightPath(steps, step_m), NoNoise(), biases);
    EXPECT_NEAR(odometry.back().translation().z(), 103.0, 1e-9);
    EXPECT_NEAR(odometry.back().translation().x(), 0.0, 1e-12);
    EXPECT_NEAR(odometry.back().translation().y(), 0.0, 1e-12);
    EXPECT_TRUE(odometry.back().linear().isIdentity(1e-12));
  }
}

TEST(OdometrySimulation, PureScaleErrorOnAnyPathScalesEveryDisplacementFromTheStart) {
  // Without heading error, step k+1 is the true step times s in the same (true) orientation,
  // so p'_k - p_0 = s (p_k - p_0).
  const std::vector<Eigen::Isometry3d> truth = WindingPath(1200);
  OdometryBiases biases;
  biases.scale_factor = 0.98;
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(truth, NoNoise(), biases);
  for (std::size_t k = 0; k < truth.size(); k += 97) {
    const Eigen::Vector3d expected = truth[0].translation() + 0.98 * (truth[k].translation() - truth[0].translation());
    EXPECT_LT((odometry[k].translation() - expected).norm(), 1e-9) << k;
    EXPECT_LT((odometry[k].linear() - truth[k].linear()).cwiseAbs().maxCoeff(), 1e-12) << k;
  }
  const OdometryDrift drift = MeasureOdometryDrift(truth, odometry);
  EXPECT_NEAR(drift.segment_rotation_error_deg_per_m, 0.0, 1e-9);
  EXPECT_NEAR(drift.final_position_error_m, 0.02 * (truth.back().translation() - truth[0].translation()).norm(), 1e-9);
}

TEST(OdometrySimulation, PureHeadingBiasBendsAStraightPathIntoAnArc) {
  // Straight level path, n = 100 steps of l = 1 m, heading bias b = 0.5 deg/m: after step k the
  // heading is k theta (theta = b l), so step k goes along (sin k theta, 0, cos k theta) (turning
  // right: +x; a rotation about camera y, which points down). Summed in closed form:
  //   x = l sin((n-1) theta / 2) sin(n theta / 2) / sin(theta / 2)
  //   z = l cos((n-1) theta / 2) sin(n theta / 2) / sin(theta / 2)
  const int n = 100;
  const double l = 1.0;
  const double theta = 0.5 * kPi / 180.0 * l;
  OdometryBiases biases;
  biases.heading_bias_deg_per_m = 0.5;
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(StraightPath(n, l), NoNoise(), biases);
  const double chord = l * std::sin(n * theta / 2) / std::sin(theta / 2);
  const Eigen::Vector3d end = odometry.back().translation();
  EXPECT_NEAR(end.x(), chord * std::sin((n - 1) * theta / 2), 1e-9);
  EXPECT_NEAR(end.y(), 0.0, 1e-9);
  EXPECT_NEAR(end.z(), chord * std::cos((n - 1) * theta / 2), 1e-9);
  // 40.55 m to the right, 87.96 m ahead: near the continuous arc of radius 1 / b = 114.6 m,
  // R (1 - cos(n theta)) = 40.93 m, R sin(n theta) = 87.78 m (the first step is not yet turned).
  EXPECT_NEAR(end.x(), 40.55, 0.01);
  EXPECT_NEAR(end.x(), (180.0 / kPi / 0.5) * (1 - std::cos(n * theta)), 0.5);
  // The final heading is n theta about camera y.
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(n * theta, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT((odometry.back().linear() - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(OdometrySimulation, MatchesTheClosedFormOfTheModelOnATiltedRollingPath) {
  // The header's equivalent form, computed independently: orientation Rot(g, psi_k) R_k, position
  // p'_{k+1} = p'_k + Rot(g, psi_k) R_k (s dt_k + n_k) with g = R_0 (0, 1, 0) (the first camera
  // rolls by 0.03 rad, so g is not the world's y). Without noise (its draws are not visible to
  // the test) the yaw is the bias alone: psi_k = b * distance so far.
  const std::vector<Eigen::Isometry3d> truth = WindingPath(200);
  OdometrySimulationOptions options = NoNoise();
  OdometryBiases biases;
  biases.scale_factor = 1.02;
  biases.heading_bias_deg_per_m = 0.3;
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(truth, options, biases);
  const Eigen::Vector3d g = truth[0].linear() * Eigen::Vector3d::UnitY();
  double psi = 0.0;
  Eigen::Vector3d position = truth[0].translation();
  for (std::size_t k = 0; k + 1 < truth.size(); ++k) {
    const Eigen::Matrix3d yaw = Eigen::AngleAxisd(psi, g).toRotationMatrix();
    position += yaw * biases.scale_factor * (truth[k + 1].translation() - truth[k].translation());
    psi += biases.heading_bias_deg_per_m * kPi / 180.0 * (truth[k + 1].translation() - truth[k].translation()).norm();
    const Eigen::Matrix3d orientation = Eigen::AngleAxisd(psi, g).toRotationMatrix() * truth[k + 1].linear();
    ASSERT_LT((odometry[k + 1].translation() - position).norm(), 1e-8) << k;
    ASSERT_LT((odometry[k + 1].linear() - orientation).cwiseAbs().maxCoeff(), 1e-10) << k;
  }
}

TEST(OdometrySimulation, SameSeedSameBytesOtherSeedOtherOdometry) {
  const std::vector<Eigen::Isometry3d> truth = WindingPath(500);
  OdometrySimulationOptions options;
  options.seed = 7;
  const std::vector<Eigen::Isometry3d> a = SimulateOdometry(truth, options);
  EXPECT_TRUE(SameBytes(a, SimulateOdometry(truth, options)));
  // The drawn biases are what the simulation uses.
  EXPECT_TRUE(SameBytes(a, SimulateOdometry(truth, options, DrawOdometryBiases(options))));
  options.seed = 8;
  const std::vector<Eigen::Isometry3d> b = SimulateOdometry(truth, options);
  EXPECT_FALSE(SameBytes(a, b));
  EXPECT_GT((a.back().translation() - b.back().translation()).norm(), 0.01);
  EXPECT_TRUE(SameBytes({truth[0]}, {a[0]}));  // both start at the first true pose
  EXPECT_TRUE(SameBytes({truth[0]}, {b[0]}));
}

TEST(OdometrySimulation, DrawnBiasesHaveTheDocumentedSpread) {
  // s = 1 + scale_error N(0, 1), b = heading_drift N(0, 1): over 4000 seeds the sample means and
  // standard deviations are within 4 standard errors (mean: sigma / 63, std: sigma / 89).
  OdometrySimulationOptions options;
  options.scale_error = 0.01;
  options.heading_drift_deg_per_m = 0.002;
  const int runs = 4000;
  double s_sum = 0, s_sq = 0, b_sum = 0, b_sq = 0, s_b = 0;
  for (int seed = 0; seed < runs; ++seed) {
    options.seed = static_cast<std::uint64_t>(seed);
    const OdometryBiases biases = DrawOdometryBiases(options);
    const double s = biases.scale_factor - 1.0;
    const double b = biases.heading_bias_deg_per_m;
    s_sum += s, s_sq += s * s, b_sum += b, b_sq += b * b, s_b += s * b;
  }
  EXPECT_NEAR(s_sum / runs, 0.0, 4 * 0.01 / std::sqrt(runs));
  EXPECT_NEAR(std::sqrt(s_sq / runs), 0.01, 4 * 0.01 / std::sqrt(2.0 * runs));
  EXPECT_NEAR(b_sum / runs, 0.0, 4 * 0.002 / std::sqrt(runs));
  EXPECT_NEAR(std::sqrt(b_sq / runs), 0.002, 4 * 0.002 / std::sqrt(2.0 * runs));
  // Independent draws: correlation near 0.
  EXPECT_NEAR(s_b / std::sqrt(s_sq * b_sq), 0.0, 4 / std::sqrt(runs));
}

TEST(OdometrySimulation, TranslationNoiseIsARandomWalkInDistance) {
  // Only translation noise sigma = 0.05 m/sqrt(m): after 100 m of 1 m steps the end is off by
  // N(0, sigma^2 100) per axis, i.e. 0.5 m per axis; over 300 seeds its RMS per axis is within
  // 15 % of that (4 standard errors of an RMS over 900 values is 9.4 %).
  OdometrySimulationOptions options = NoNoise();
  options.translation_noise_m_per_sqrt_m = 0.05;
  const std::vector<Eigen::Isometry3d> truth = StraightPath(100, 1.0);
  double squares = 0.0;
  const int runs = 300;
  for (int seed = 0; seed < runs; ++seed) {
    options.seed = static_cast<std::uint64_t>(seed);
    squares += (SimulateOdometry(truth, options).back().translation() - truth.back().translation()).squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(squares / (3.0 * runs)), 0.5, 0.075);
}

TEST(OdometrySimulation, DefaultsDriftAboutOnePercentOnALongDrive) {
  // A 3 km drive of 1 m steps, turning gently: with the defaults the KITTI-style translation
  // error over 50 seeds has a median between 0.5 % and 2 % ("about 1 %").
  std::vector<Eigen::Isometry3d> truth;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  for (int k = 0; k <= 3000; ++k) {
    const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.8 * std::sin(k / 300.0), Eigen::Vector3d::UnitY()).toRotationMatrix();
    truth.push_back(Pose(rotation, position));
    position += rotation * Eigen::Vector3d::UnitZ();
  }
  std::vector<double> errors;
  OdometrySimulationOptions options;
  for (int seed = 0; seed < 50; ++seed) {
    options.seed = static_cast<std::uint64_t>(seed);
    errors.push_back(MeasureOdometryDrift(truth, SimulateOdometry(truth, options)).segment_translation_error_percent);
  }
  std::sort(errors.begin(), errors.end());
  const double median = 0.5 * (errors[24] + errors[25]);
  EXPECT_GT(median, 0.5);
  EXPECT_LT(median, 2.0);
}

TEST(OdometrySimulation, OptionsCheckListsEveryProblem) {
  OdometrySimulationOptions options;
  options.scale_error = -0.1;
  options.heading_drift_deg_per_m = std::nan("");
  options.heading_noise_deg_per_sqrt_m = -1;
  options.translation_noise_m_per_sqrt_m = -1;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { options.Check(); },
                                               {"scale_error", "heading_drift_deg_per_m", "heading_noise_deg_per_sqrt_m",
                                                "translation_noise_m_per_sqrt_m"}));
  options = OdometrySimulationOptions{};
  options.scale_error = 0.5;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { options.Check(); }, {"scale_error must be < 0.2"}));
  std::vector<Eigen::Isometry3d> truth = StraightPath(3, 1.0);
  truth[2].translation().x() = std::nan("");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { SimulateOdometry(truth, OdometrySimulationOptions{}); },
                                               {"true pose 2", "non-finite"}));
}

TEST(OdometryDrift, SegmentsFollowTheKittiRule) {
  // 1 m steps along a straight 250 m path: starts every 10 frames; a 100 m segment from frame a
  // ends at frame a + 101 (the first whose distance exceeds 100 m), so starts 0..140 have one
  // (15), 200 m: starts 0..40 (5); 300 m: none. An odometry offset by a constant has no segment
  // error but a final error of the offset.
  const std::vector<Eigen::Isometry3d> truth = StraightPath(250, 1.0);
  std::vector<Eigen::Isometry3d> shifted = truth;
  for (auto& pose : shifted) pose.translation() += Eigen::Vector3d(3, 4, 0);
  const OdometryDrift drift = MeasureOdometryDrift(truth, shifted);
  EXPECT_EQ(drift.num_poses, 251);
  EXPECT_EQ(drift.num_segments, 20);
  EXPECT_NEAR(drift.path_length_m, 250.0, 1e-9);
  EXPECT_NEAR(drift.final_position_error_m, 5.0, 1e-12);
  EXPECT_NEAR(drift.final_position_error_percent, 2.0, 1e-12);
  EXPECT_NEAR(drift.segment_translation_error_percent, 0.0, 1e-12);
  // A 99 m path has no segment.
  const std::vector<Eigen::Isometry3d> short_path = StraightPath(99, 1.0);
  const OdometryDrift none = MeasureOdometryDrift(short_path, short_path);
  EXPECT_EQ(none.num_segments, 0);
  EXPECT_TRUE(std::isnan(none.segment_translation_error_percent));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { MeasureOdometryDrift(truth, short_path); }, {"as many"}));
}

// Mean of (L + 1) / L over the KITTI segments of a straight path of `steps` 1 m steps: a segment
// of nominal length L from pose a ends at pose a + L + 1 (the first beyond L), which exists for
// the starts a = 0, 10, ... up to steps - L - 1.
double StraightSegmentLengthRatio(int steps) {
  double sum = 0.0;
  int count = 0;
  for (int length = 100; length <= 800; length += 100) {
    const int starts = steps - length - 1 >= 0 ? (steps - length - 1) / 10 + 1 : 0;
    sum += starts * (length + 1.0) / length;
    count += starts;
  }
  return sum / count;
}

TEST(OdometryDrift, ScaleErrorOnAStraightRoadIsTheSegmentErrorTimesItsLengthRatio) {
  // Pure scale s: a segment's end is off by |s - 1| times its end-to-end distance (here L + 1 m),
  // and the metric divides by L.
  const std::vector<Eigen::Isometry3d> truth = StraightPath(1000, 1.0);
  OdometryBiases biases;
  biases.scale_factor = 1.02;
  const OdometryDrift drift = MeasureOdometryDrift(truth, SimulateOdometry(truth, NoNoise(), biases));
  EXPECT_EQ(drift.num_segments, 90 + 80 + 70 + 60 + 50 + 40 + 30 + 20);
  EXPECT_NEAR(drift.segment_translation_error_percent, 2.0 * StraightSegmentLengthRatio(1000), 1e-9);
  EXPECT_NEAR(drift.segment_rotation_error_deg_per_m, 0.0, 1e-12);
  EXPECT_NEAR(drift.final_position_error_m, 20.0, 1e-9);
}

TEST(OdometryDrift, HeadingErrorOfOneSegmentIsHandComputed) {
  // 102 poses 1 m apart on a straight line: the only segment is 100 m from pose 0, ending at pose
  // 101 (the first beyond 100 m), its error divided by L = 100 m. Odometry: the path turned by
  // 1 degree about y after pose 0, so its end lies 101 m along (sin 1deg, 0, cos 1deg): the end
  // is 2 * 101 * sin(0.5 deg) off and turned by 1 degree.
  const std::vector<Eigen::Isometry3d> truth = StraightPath(101, 1.0);
  std::vector<Eigen::Isometry3d> odometry = truth;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (auto& pose : odometry) pose = Pose(turn, turn * pose.translation());
  odometry[0] = truth[0];  // segment start is the only pose the error is relative to
  const OdometryDrift drift = MeasureOdometryDrift(truth, odometry);
  ASSERT_EQ(drift.num_segments, 1);
  EXPECT_NEAR(drift.segment_translation_error_percent, 100.0 * 2 * 101 * std::sin(0.5 * kPi / 180.0) / 100.0, 1e-9);
  EXPECT_NEAR(drift.segment_rotation_error_deg_per_m, 1.0 / 100.0, 1e-9);
}

}  // namespace
}  // namespace loopdetect
