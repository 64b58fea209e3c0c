// The metric position-on-old-path model (verification/absolute_pose.h): facade points seen by two
// old cameras 2 m apart on a street along z are triangulated with their poses, and a query camera
// that sees them is localised by its absolute pose. Exact synthetic geometry (the answers are the
// scene's own cameras), then pixel noise and wrong correspondences.
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "loopdetect/core/random.h"
#include "loopdetect/verification/absolute_pose.h"

namespace loopdetect::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
const CameraIntrinsics kCamera{718.0, 718.0, 607.0, 185.0};  // KITTI-like, 1241 x 376

// A camera at `centre` looking along +z turned `yaw_deg` towards +x (y down).
CameraPose Camera(const Eigen::Vector3d& centre, double yaw_deg = 0.0) {
  CameraPose p;
  p.rotation = Eigen::AngleAxisd(yaw_deg * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  p.centre = centre;
  return p;
}

// Facade points 6 m either side of the street, 0-5 m above the road (y up is -y), z 5-60 m.
std::vector<Eigen::Vector3d> Street(std::uint64_t seed) {
  Random rng(seed);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 2000; ++i)
    points.emplace_back(rng.Uniform() < 0.5 ? -6.0 : 6.0, 1.65 - 5.0 * rng.Uniform(), 5.0 + 55.0 * rng.Uniform());
  return points;
}

bool InImage(const Eigen::Vector2d& p) { return p.x() >= 0 && p.x() < 1241 && p.y() >= 0 && p.y() < 376; }

struct Scene {
  std::vector<Eigen::Vector3d> world;  // triangulated from the old pair
  std::vector<Eigen::Vector2d> pixels;  // where the query sees them
};

// The old cameras at z = old_z and old_z + 2 (on the path x = 0) triangulate what they both see;
// the query sees those points at `query`. Pixels get uniform noise of +-noise_px / 2.
Scene Observe(const CameraPose& query, double old_z, double noise_px, std::uint64_t seed) {
  const CameraPose a = Camera({0, 0, old_z}), b = Camera({0, 0, old_z + 2});
  Random rng(seed);
  auto noisy = [&](Eigen::Vector2d p) {
    return Eigen::Vector2d(p.x() + noise_px * (rng.Uniform() - 0.5), p.y() + noise_px * (rng.Uniform() - 0.5));
  };
  Scene s;
  for (const Eigen::Vector3d& x : Street(seed)) {
    const std::optional<Eigen::Vector2d> pa = Project(kCamera, a, x), pb = Project(kCamera, b, x), pq = Project(kCamera, query, x);
    if (!pa || !pb || !pq || !InImage(*pa) || !InImage(*pb) || !InImage(*pq)) continue;
    const std::optional<Eigen::Vector3d> t = Triangulate(kCamera, a, noisy(*pa), b, noisy(*pb), TriangulationOptions{});
    if (!t) continue;
    s.world.push_back(*t);
    s.pixels.push_back(noisy(*pq));
  }
  return s;
}

TEST(Triangulate, ExactRaysGiveThePointAndBadOnesNothing) {
  const CameraPose a = Camera({0, 0, 0}), b = Camera({0, 0, 2}, 3.0);
  const Eigen::Vector3d x(6.0, -1.0, 12.0);
  const std::optional<Eigen::Vector3d> t =
      Triangulate(kCamera, a, *Project(kCamera, a, x), b, *Project(kCamera, b, x), TriangulationOptions{});
  ASSERT_TRUE(t.has_value());
  EXPECT_LT((*t - x).norm(), 1e-9);
  // Straight ahead of a forward motion: the rays are parallel (no parallax).
  const Eigen::Vector3d ahead(0.0, 0.0, 30.0);
  EXPECT_FALSE(Triangulate(kCamera, Camera({0, 0, 0}), *Project(kCamera, Camera({0, 0, 0}), ahead), Camera({0, 0, 2}),
                           *Project(kCamera, Camera({0, 0, 2}), ahead), TriangulationOptions{}));
  // 20 px off in b: the rays miss each other by more than the reprojection bound.
  Eigen::Vector2d off = *Project(kCamera, b, x);
  off.y() += 20.0;
  EXPECT_FALSE(Triangulate(kCamera, a, *Project(kCamera, a, x), b, off, TriangulationOptions{}));
  // Parallax at x: 4.4 degrees; a 10-degree minimum refuses it.
  TriangulationOptions strict;
  strict.min_parallax_deg = 10.0;
  EXPECT_FALSE(Triangulate(kCamera, a, *Project(kCamera, a, x), b, *Project(kCamera, b, x), strict));
}

// The query's centre against the truth, for the geometry of the issue: a parallel lane 3 m and
// 5 m beside the old path, a road that parts from it at 10 degrees, a crossing street's camera
// turned 90 degrees at the crossing, and the old path itself between and beyond the old frames.
struct Case {
  const char* name;
  CameraPose query;
  double old_z;  // the old pair: z = old_z and old_z + 2 (the candidate and its neighbour)
};

// The parting road leaves the old path at z = 0; the old pair is the one nearest the query.
Eigen::Vector3d OnPartingRoad(double metres) {
  return {metres * std::sin(10 * kPi / 180), 0, metres * std::cos(10 * kPi / 180)};
}

std::vector<Case> Cases() {
  return {{"on the path, between the old frames", Camera({0, 0, 1}), 0.0},
          {"on the path, 3 m ahead of the old frames", Camera({0, 0, 5}), 0.0},
          {"lane 3 m beside", Camera({3, 0, 1.5}), 0.0},
          {"lane 5 m beside", Camera({-5, 0, 2.5}), 2.0},
          {"road parting at 10 degrees, 12 m on (2.1 m aside)", Camera(OnPartingRoad(12), 10.0), 11.0},
          {"road parting at 10 degrees, 30 m on (5.2 m aside)", Camera(OnPartingRoad(30), 10.0), 29.0},
          {"crossing, turned 60 degrees", Camera({0, 0, 8}, 60.0), 6.0}};
}

TEST(AbsolutePose, ExactGeometryGivesTheQuerysCentre) {
  for (const Case& c : Cases()) {
    const Scene s = Observe(c.query, c.old_z, 0.0, 3);
    ASSERT_GE(s.world.size(), 12u) << c.name;
    const AbsolutePose p = EstimateAbsolutePose(kCamera, s.world, s.pixels, AbsolutePoseOptions{});
    ASSERT_TRUE(p.found) << c.name;
    EXPECT_LT((p.pose.centre - c.query.centre).norm(), 1e-6) << c.name;
    EXPECT_LT((p.pose.rotation - c.query.rotation).norm(), 1e-6) << c.name;
    EXPECT_EQ(p.num_inliers, static_cast<int>(s.world.size())) << c.name;
  }
}

TEST(AbsolutePose, NoisyPixelsAndWrongMatchesStillPlaceTheQueryWithinDecimetres) {
  for (const Case& c : Cases()) {
    Scene s = Observe(c.query, c.old_z, 1.0, 5);
    const std::size_t good = s.world.size();
    ASSERT_GE(good, 15u) << c.name;
    // A third as many wrong correspondences: a true point with another point's pixel.
    Random rng(7);
    for (std::size_t i = 0; i < good / 3; ++i) {
      s.world.push_back(s.world[rng.Below(good)]);
      s.pixels.emplace_back(1241 * rng.Uniform(), 376 * rng.Uniform());
    }
    const AbsolutePose p = EstimateAbsolutePose(kCamera, s.world, s.pixels, AbsolutePoseOptions{});
    ASSERT_TRUE(p.found) << c.name;
    EXPECT_LT((p.pose.centre - c.query.centre).norm(), 0.25) << c.name;
    int wrong_inliers = 0;
    for (std::size_t i = good; i < s.world.size(); ++i) wrong_inliers += p.inlier[i] ? 1 : 0;
    EXPECT_LE(wrong_inliers, 2) << c.name;  // a random pixel lands within 3 px by chance, rarely
    // Same inputs and seed, same answer.
    const AbsolutePose again = EstimateAbsolutePose(kCamera, s.world, s.pixels, AbsolutePoseOptions{});
    EXPECT_EQ(again.pose.centre, p.pose.centre) << c.name;
  }
}

TEST(AbsolutePose, TooFewOrInconsistentCorrespondencesAreNotFound) {
  const Scene s = Observe(Camera({3, 0, 1.5}), 0.0, 0.0, 3);
  std::vector<Eigen::Vector3d> few(s.world.begin(), s.world.begin() + 11);
  std::vector<Eigen::Vector2d> few_pixels(s.pixels.begin(), s.pixels.begin() + 11);
  EXPECT_FALSE(EstimateAbsolutePose(kCamera, few, few_pixels, AbsolutePoseOptions{}).found);  // min_inliers 12
  Random rng(9);
  std::vector<Eigen::Vector2d> random_pixels;
  for (std::size_t i = 0; i < s.world.size(); ++i) random_pixels.emplace_back(1241 * rng.Uniform(), 376 * rng.Uniform());
  EXPECT_FALSE(EstimateAbsolutePose(kCamera, s.world, random_pixels, AbsolutePoseOptions{}).found);
}

// Gaussian noise of unit variance (Box-Muller on the seeded generator).
double Gaussian(Random* rng) {
  const double u = std::max(rng->Uniform(), 1e-300), v = rng->Uniform();
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * kPi * v);
}

Eigen::Vector2d WithNoise(const Eigen::Vector2d& p, double sigma_px, Random* rng) {
  const double dx = sigma_px * Gaussian(rng);
  return {p.x() + dx, p.y() + sigma_px * Gaussian(rng)};
}

Eigen::Vector3d RotationVector(const Eigen::Matrix3d& m) {
  const Eigen::AngleAxisd a(Eigen::Quaterniond(m).normalized());
  return a.axis() * a.angle();
}

// The oracle is Monte Carlo: thousands of triangulations of one point under Gaussian pixel noise
// of 1 px, their sample covariance against the first-order one.
TEST(TriangulationCovariance, MatchesTheSpreadOfNoisyTriangulations) {
  const CameraPose a = Camera({0, 0, 0}), b = Camera({0, 0, 2}, 3.0);
  const Eigen::Vector3d x(6.0, -1.0, 12.0);
  const Eigen::Matrix3d predicted = TriangulationCovariance(kCamera, a, b, x);
  TriangulationOptions loose;  // no selection by reprojection: it would trim the tails
  loose.max_reprojection_px = 1e9;
  loose.min_parallax_deg = 0.01;
  Random rng(11);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 4000; ++i) {
    const std::optional<Eigen::Vector3d> t =
        Triangulate(kCamera, a, WithNoise(*Project(kCamera, a, x), 1.0, &rng), b, WithNoise(*Project(kCamera, b, x), 1.0, &rng), loose);
    ASSERT_TRUE(t.has_value());
    samples.push_back(*t);
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& t : samples) mean += t / static_cast<double>(samples.size());
  Eigen::Matrix3d sample = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& t : samples) sample += (t - mean) * (t - mean).transpose() / static_cast<double>(samples.size() - 1);
  // The spread is mostly in depth: about 0.17 m along the ray, a few mm across it.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(std::sqrt(sample(k, k)), std::sqrt(predicted(k, k)), 0.1 * std::sqrt(predicted(k, k))) << k;
  const Eigen::Vector3d ray = (x - a.centre).normalized();
  EXPECT_NEAR(std::sqrt(ray.dot(sample * ray)), std::sqrt(ray.dot(predicted * ray)), 0.1 * std::sqrt(ray.dot(predicted * ray)));
  EXPECT_GT(std::sqrt(ray.dot(predicted * ray)), 0.05);
  // Behind a camera: no covariance.
  EXPECT_TRUE(TriangulationCovariance(kCamera, a, b, Eigen::Vector3d(0.0, 0.0, -5.0)).isZero(0.0));
}

// The weighted refinement and its covariance against Monte Carlo: each trial triangulates the
// street from the old pair under fresh 1 px Gaussian noise, observes it from the query with 1 px,
// and estimates the pose. Oracles: the true pose (errors), the trials' spread (covariance), the
// noise itself (sigma_px).
TEST(AbsolutePose, WeightedRefinementAndItsCovarianceAgainstNoisyTrials) {
  const std::vector<Case> cases = Cases();
  for (const std::size_t c : {std::size_t{2}, std::size_t{5}, std::size_t{6}}) {  // lane 3 m, parting road, crossing
    const Case& k = cases[c];
    const CameraPose a = Camera({0, 0, k.old_z}), b = Camera({0, 0, k.old_z + 2});
    Random rng(21);
    using Vector6 = Eigen::Matrix<double, 6, 1>;
    Vector6 consensus_sq = Vector6::Zero(), weighted_sq = Vector6::Zero(), predicted = Vector6::Zero(), unweighted = Vector6::Zero();
    std::vector<double> normalised;
    double sigma = 0.0;
    const int trials = 100;
    for (int trial = 0; trial < trials; ++trial) {
      std::vector<Eigen::Vector3d> world;
      std::vector<Eigen::Matrix3d> covariances;
      std::vector<Eigen::Vector2d> pixels;
      for (const Eigen::Vector3d& x : Street(3)) {
        const std::optional<Eigen::Vector2d> pa = Project(kCamera, a, x), pb = Project(kCamera, b, x), pq = Project(kCamera, k.query, x);
        if (!pa || !pb || !pq || !InImage(*pa) || !InImage(*pb) || !InImage(*pq)) continue;
        const std::optional<Eigen::Vector3d> t =
            Triangulate(kCamera, a, WithNoise(*pa, 1.0, &rng), b, WithNoise(*pb, 1.0, &rng), TriangulationOptions{});
        if (!t) continue;
        world.push_back(*t);
        covariances.push_back(TriangulationCovariance(kCamera, a, b, *t));
        pixels.push_back(WithNoise(*pq, 1.0, &rng));
      }
      const AbsolutePose p = EstimateAbsolutePose(kCamera, world, pixels, AbsolutePoseOptions{}, covariances);
      const AbsolutePose q = EstimateAbsolutePose(kCamera, world, pixels, AbsolutePoseOptions{});  // points taken as exact
      ASSERT_TRUE(p.found && p.weighted && q.found && q.weighted) << k.name;
      ASSERT_EQ(p.pose.centre, q.pose.centre) << k.name;  // the consensus pose does not depend on them
      auto error = [&](const CameraPose& pose) {
        Vector6 e;
        e.head<3>() = RotationVector(pose.rotation.transpose() * k.query.rotation);
        e.tail<3>() = k.query.centre - pose.centre;
        return e;
      };
      consensus_sq += error(p.pose).cwiseAbs2();
      const Vector6 e = error(p.weighted_pose);
      weighted_sq += e.cwiseAbs2();
      predicted += p.covariance.diagonal();
      normalised.push_back(e.dot(p.covariance.ldlt().solve(e)));
      const Vector6 f = error(q.weighted_pose);
      unweighted(0) += f.dot(q.covariance.ldlt().solve(f));
      sigma += p.sigma_px;
    }
    const Vector6 consensus_rms = (consensus_sq / trials).cwiseSqrt(), weighted_rms = (weighted_sq / trials).cwiseSqrt();
    const Vector6 predicted_sd = (predicted / trials).cwiseSqrt();
    // The weighted pose is closer to the truth than the consensus pose's 3 px inliers fitted
    // exactly, in the lateral position (x) and the yaw (about y): 3-7x beside the old path, where
    // most points are far and uncertain; at the crossing (near facades) 1.3x.
    const bool far_points = c != 6;
    EXPECT_LT(weighted_rms(1), (far_points ? 0.5 : 1.0) * consensus_rms(1)) << k.name;
    EXPECT_LT(weighted_rms(3), (far_points ? 0.5 : 1.0) * consensus_rms(3)) << k.name;
    // Per axis its predicted standard deviation is that of the trials within a factor 2.5 (mostly
    // within 1.3; the parting road's yaw is 2.2x too small). Taken together
    // (the normalised error, chi-square with 6 degrees of freedom if exact: median 5.35) it is
    // 1.5-3x too small here: every far point's depth is biased a little outwards (the
    // triangulation's nonlinearity, the same for all points), which no per-point covariance holds.
    for (int axis = 0; axis < 6; ++axis) {
      EXPECT_GT(predicted_sd(axis), weighted_rms(axis) / 2.5) << k.name << " axis " << axis;
      EXPECT_LT(predicted_sd(axis), weighted_rms(axis) * 2.5) << k.name << " axis " << axis;
    }
    std::sort(normalised.begin(), normalised.end());
    const double median = normalised[normalised.size() / 2];
    EXPECT_GT(median, 3.0) << k.name;
    EXPECT_LT(median, 18.0) << k.name;
    // With the points taken as exact it is far worse where they are far: their uncertainty is
    // what matters there.
    if (far_points) {
      EXPECT_GT(unweighted(0) / trials, 2.0 * median) << k.name;
    }
    EXPECT_NEAR(sigma / trials, 1.0, 0.1) << k.name;  // the pixels' own noise, read off the residuals
  }
}

}  // namespace
}  // namespace loopdetect::internal
