// The pose walk on a synthetic street: a forward camera drives down a corridor of textured points
// twice; on the second pass every verified match must be the old frame at the query's position.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "loopdetect/core/random.h"
#include "loopdetect/loop_detector.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

struct Street {
  std::vector<Eigen::Vector3d> points;
  std::vector<Descriptor256> descriptors;
};

Street MakeStreet(std::uint64_t seed) {
  internal::Random rng(seed);
  Street s;
  for (int i = 0; i < 6000; ++i) {
    const double side = rng.Uniform() < 0.5 ? -1.0 : 1.0;
    s.points.emplace_back(side * (3.0 + 6.0 * rng.Uniform()), -3.0 + 4.5 * rng.Uniform(), 90.0 * rng.Uniform());
    s.descriptors.push_back(test::RandomDescriptor(rng));
  }
  return s;
}

const CameraIntrinsics kCamera{400.0, 400.0, 320.0, 240.0};

// The view from `centre`, turned `yaw` radians from +z towards +x, 640x480, with a few descriptor
// bits flipped.
Features View(const Street& s, const Eigen::Vector3d& centre, double yaw, internal::Random& rng) {
  Features f;
  f.image_width = 640;
  f.image_height = 480;
  const Eigen::Matrix3d world_to_camera = Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const Eigen::Vector3d p = world_to_camera * (s.points[i] - centre);
    if (p.z() < 1.0 || p.z() > 30.0) continue;
    const double u = kCamera.fx * p.x() / p.z() + kCamera.cx, v = kCamera.fy * p.y() / p.z() + kCamera.cy;
    if (u < 0 || u >= 640 || v < 0 || v >= 480) continue;
    Keypoint k;
    k.x = static_cast<float>(u + 0.3 * (rng.Uniform() - 0.5));
    k.y = static_cast<float>(v + 0.3 * (rng.Uniform() - 0.5));
    k.size = 31.f;
    f.keypoints.push_back(k);
    Descriptor256 d = s.descriptors[i];
    for (int flip = 0; flip < 3; ++flip) {
      const int bit = static_cast<int>(rng.Below(256));
      d.words[bit >> 6] ^= std::uint64_t{1} << (bit & 63);
    }
    f.descriptors.push_back(d);
  }
  return f;
}


// A detector with a vocabulary trained on every frame of the drives.
LoopDetector DetectorFor(const std::vector<Features>& frames, const LoopDetectorOptions& options) {
  std::vector<std::vector<Descriptor256>> training;
  for (const Features& f : frames) training.push_back(f.descriptors);
  VocabularyTrainOptions vo;
  vo.branching = 8;
  vo.levels = 4;
  return LoopDetector(std::make_shared<const Vocabulary>(Vocabulary::Train(training, vo)), options, {}, kCamera);
}

// Runs both passes (first z = 0..50 m, `spacing_m` apart at 1 m/s; then again 100 s later,
// `second_drive_x` metres to the side) and returns, per detected loop on the first (`pass` 0) or
// second pass, the distance along the street between the query and its match, metres.
std::vector<double> LoopDistances(const LoopDetectorOptions& options, int pass, double second_drive_x = 0.0,
                                  double spacing_m = 1.0) {
  const Street street = MakeStreet(7);
  internal::Random rng(11);
  std::vector<Features> frames;
  std::vector<double> z;
  const int per_drive = static_cast<int>(std::lround(50.0 / spacing_m)) + 1;
  for (int p = 0; p < 2; ++p)
    for (int i = 0; i < per_drive; ++i) {
      z.push_back(i * spacing_m);
      frames.push_back(View(street, Eigen::Vector3d(p == 1 ? second_drive_x : 0.0, 0, z.back()), 0.0, rng));
    }
  LoopDetector detector = DetectorFor(frames, options);
  std::vector<double> distances;
  const auto first = static_cast<std::size_t>(per_drive);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const double t = f < first ? z[f] : 100.0 + z[f];  // 1 m/s
    const DetectionResult r = detector.Process(frames[f], t);
    if ((f >= first) == (pass == 1) && r.status == DetectionStatus::kLoop) distances.push_back(std::abs(z[f] - z[static_cast<std::size_t>(r.match)]));
  }
  return distances;
}

TEST(PoseWalk, EveryLoopOfTheRevisitMatchesTheOldFrameAtTheQuerysPosition) {
  LoopDetectorOptions options;
  options.pose_walk_steps = 30;
  const std::vector<double> distances = LoopDistances(options, 1);
  ASSERT_GE(distances.size(), 20u);
  for (double d : distances) EXPECT_LE(d, 1.0);
}

// A walk whose steps use a one-start pose must find the same places; the reported pose of the
// match is the full one (its own verification), so the match is at the query's position too.
TEST(PoseWalk, ACheaperStepPoseStillEndsAtTheQuerysPosition) {
  LoopDetectorOptions options;
  options.pose_walk_steps = 30;
  options.verification.pose_essential_ransacs = 3;
  options.pose_walk_essential_ransacs = 0;
  const std::vector<double> distances = LoopDistances(options, 1);
  ASSERT_GE(distances.size(), 20u);
  for (double d : distances) EXPECT_LE(d, 1.0);
}

// Driving straight ahead, frames a few seconds old see the same street from metres behind:
// DLoopDetector reports them as loops; the walk finds that the old path never reaches the query.
TEST(PoseWalk, MatchesFromBehindOnAStraightFirstDriveAreRejected) {
  LoopDetectorOptions options;
  ASSERT_GE(LoopDistances(options, 0).size(), 10u);
  options.pose_walk_steps = 30;
  EXPECT_TRUE(LoopDistances(options, 0).empty());
}

// The second drive follows the street to z = 20 m, then turns right (10 degrees a metre) and leaves
// it, while the first drive went straight on: the views after the turn still share the street
// ahead with old frames that are metres away. Returns per loop of the second drive the distance
// between the query's and the match's centres, metres.
std::vector<double> TurnOffDistances(const LoopDetectorOptions& options) {
  const Street street = MakeStreet(7);
  internal::Random rng(11);
  std::vector<Features> frames;
  std::vector<Eigen::Vector3d> centres;
  for (int i = 0; i <= 50; ++i) centres.emplace_back(0, 0, i);
  const std::size_t first_drive = centres.size();
  Eigen::Vector3d c(0, 0, 0);
  std::vector<double> yaws(first_drive, 0.0);
  double yaw = 0.0;
  for (int i = 0; i <= 40; ++i) {
    centres.push_back(c);
    yaws.push_back(yaw);
    if (i >= 20) yaw = std::min(yaw + 10.0 * M_PI / 180.0, M_PI / 2);
    c += Eigen::Vector3d(std::sin(yaw), 0, std::cos(yaw));
  }
  for (std::size_t i = 0; i < centres.size(); ++i) frames.push_back(View(street, centres[i], yaws[i], rng));
  LoopDetector detector = DetectorFor(frames, options);
  std::vector<double> distances;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const double t = f < first_drive ? static_cast<double>(f) : 100.0 + static_cast<double>(f - first_drive);
    const DetectionResult r = detector.Process(frames[f], t);
    if (f >= first_drive && r.status == DetectionStatus::kLoop)
      distances.push_back((centres[f] - centres[static_cast<std::size_t>(r.match)]).norm());
  }
  return distances;
}

// The shipped walk (config/kitti05.yaml): sides confirmed by the next old frame, the crossing
// refined. Neither may stop or move true crossings: the same places as without them.
LoopDetectorOptions ShippedWalk() {
  LoopDetectorOptions options;
  options.pose_walk_steps = 30;
  options.pose_walk_confirm_side = true;
  options.pose_walk_refine_crossing = true;
  options.pose_walk_cos = 0.5;
  return options;
}

TEST(PoseWalk, ConfirmedSidesStillEndAtTheQuerysPosition) {
  const std::vector<double> distances = LoopDistances(ShippedWalk(), 1);
  ASSERT_GE(distances.size(), 20u);
  for (double d : distances) EXPECT_LE(d, 1.0);
  EXPECT_TRUE(LoopDistances(ShippedWalk(), 0).empty());
}

// A second drive 2 m beside the first, frames 0.5 m apart: the old camera leaves the 60-degree
// "ahead" cone 1.2 m before it passes the query; the refined crossing is where it passes.
TEST(PoseWalk, ARefinedCrossingOfAParallelDriveIsTheOldFrameBesideTheQuery) {
  const std::vector<double> refined = LoopDistances(ShippedWalk(), 1, 2.0, 0.5);
  ASSERT_GE(refined.size(), 80u);
  for (double d : refined) EXPECT_LE(d, 1.0);
  LoopDetectorOptions unrefined = ShippedWalk();
  unrefined.pose_walk_refine_crossing = false;
  const std::vector<double> at_cone_edge = LoopDistances(unrefined, 1, 2.0, 0.5);
  ASSERT_FALSE(at_cone_edge.empty());
  EXPECT_GT(*std::max_element(at_cone_edge.begin(), at_cone_edge.end()), 1.0);  // what the refinement mends
}

TEST(PoseWalk, ASecondDriveThatTurnsOffTheStreetMatchesOnlyNearbyOldFrames) {
  for (const bool confirm : {false, true}) {
    LoopDetectorOptions options = ShippedWalk();
    options.pose_walk_confirm_side = confirm;
    const std::vector<double> distances = TurnOffDistances(options);
    ASSERT_GE(distances.size(), 20u) << confirm;
    for (double d : distances) EXPECT_LE(d, 4.0) << confirm;
  }
}

// DetectorMode::kLocalise on the same street. The odometry drifts: positions scaled by 1.01 and
// turned 2 degrees about the vertical, plus an offset of 0.02 m per second (so the second drive's
// odometry is 2+ m off the first's): only the old frames' poses next to each other are used, and
// those stay locally metric.
struct LocaliseOutcome {
  std::vector<double> loop_distances;  // |query - match| of the loops of the second drive, metres
  int too_far = 0;                     // second-drive frames rejected as too far
  int first_drive_loops = 0;
  // Largest |reported loop_distance - true distance to the old path| over loops and too-far frames
  // (with odometry: metres of the odometry, which is 1 % long).
  double max_distance_error_m = 0.0;
  // With odometry, over the same frames: largest error of the metric pose relative to the
  // candidate, against the true one (every camera looks along +z: rotation identity, translation
  // the difference of the true centres), metres and degrees.
  double max_metric_translation_error_m = 0.0;
  double max_metric_rotation_error_deg = 0.0;
};

LocaliseOutcome Localise(double second_drive_x, bool with_odometry) {
  LoopDetectorOptions options;
  options.mode = DetectorMode::kLocalise;
  const Street street = MakeStreet(7);
  internal::Random rng(11);
  std::vector<Features> frames;
  std::vector<Eigen::Vector3d> centres;
  for (int p = 0; p < 2; ++p)
    for (int i = 0; i <= 50; ++i) {
      centres.emplace_back(p == 1 ? second_drive_x : 0.0, 0.0, i);
      frames.push_back(View(street, centres.back(), 0.0, rng));
    }
  LoopDetector detector = DetectorFor(frames, options);
  const Eigen::Quaterniond drift_rotation(Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  LocaliseOutcome out;
  auto time_of = [](std::size_t f) { return f > 50 ? 100.0 + static_cast<double>(f - 51) : static_cast<double>(f); };
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const bool second = f > 50;
    const double t = time_of(f);
    std::optional<OdometryPose> odometry;
    if (with_odometry) {
      odometry = OdometryPose{drift_rotation, drift_rotation * (1.01 * centres[f]) + Eigen::Vector3d(0.02 * t, 0.0, 0.0)};
    }
    const DetectionResult r = detector.Process(frames[f], t, odometry);
    if (r.status == DetectionStatus::kLoop && !second) ++out.first_drive_loops;
    if (r.status == DetectionStatus::kLoop && second)
      out.loop_distances.push_back((centres[f] - centres[static_cast<std::size_t>(r.match)]).norm());
    if (r.status == DetectionStatus::kTooFar && second) ++out.too_far;
    if (r.status == DetectionStatus::kLoop || r.status == DetectionStatus::kTooFar) {
      EXPECT_EQ(r.localisation_metric, with_odometry);
      EXPECT_GE(r.localisation_views, 2);
      // The true distance to the old path: the first drive's frames older than dislocal_s (2 s).
      double truth = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j <= 50; ++j)
        if (time_of(j) < t - 2.0) truth = std::min(truth, (centres[f] - centres[j]).norm());
      if (with_odometry) out.max_distance_error_m = std::max(out.max_distance_error_m, std::abs(r.loop_distance - truth));
      EXPECT_EQ(r.has_metric_pose, with_odometry);
      if (with_odometry) {
        const Eigen::Vector3d t_true = centres[f] - centres[static_cast<std::size_t>(r.candidate)];
        out.max_metric_translation_error_m = std::max(out.max_metric_translation_error_m, (r.metric_translation - t_true).norm());
        out.max_metric_rotation_error_deg =
            std::max(out.max_metric_rotation_error_deg, Eigen::AngleAxisd(r.metric_rotation).angle() * 180.0 / M_PI);
      }
    }
  }
  return out;
}

TEST(Localise, TheSameLaneMatchesTheOldFrameAtTheQuerysPosition) {
  for (const bool odometry : {true, false}) {
    const LocaliseOutcome o = Localise(0.0, odometry);
    ASSERT_GE(o.loop_distances.size(), 20u) << odometry;
    for (double d : o.loop_distances) EXPECT_LE(d, 1.0) << odometry;
    EXPECT_EQ(o.too_far, 0) << odometry;
    // Without odometry, frames a few seconds old see the same street from behind and the old path
    // never reaches the query. With odometry the query is put in metres ahead of them: loops of
    // the recent past (2-4 m behind, outside dislocal_s) are reported at their true distance
    // (the ground truth's min_gap_s ignores them).
    if (odometry) {
      EXPECT_LE(o.max_distance_error_m, 0.1 + 0.01 * 4.0);
      // The pose a back end gets: metric to within the distance bound, straight to a fraction of a
      // degree (every odometry pose carries the same 2 degree turn, which the relative pose cancels).
      EXPECT_LE(o.max_metric_translation_error_m, 0.1 + 0.01 * 4.0);
      EXPECT_LE(o.max_metric_rotation_error_deg, 0.5);
    } else {
      EXPECT_EQ(o.first_drive_loops, 0);
    }
  }
}

TEST(Localise, WithOdometryALaneFiveMetresBesideIsTooFarAndTwoAndAHalfIsALoop) {
  const LocaliseOutcome far = Localise(5.0, true);
  EXPECT_TRUE(far.loop_distances.empty());
  EXPECT_GE(far.too_far, 10);
  // The test odometry's sideways drift (0.02 m per metre) turns an old pair's baseline 1.1 degrees
  // against its orientations, which bends the triangulated street: 0.5 m at 5 m beside (0.16 m
  // without that drift).
  EXPECT_LE(far.max_distance_error_m, 0.6);
  // The bent street turns the absolute pose by up to that 1.1 degrees and moves it sideways and
  // along the street, the more the wider the old pairs (up to 12 m apart): 0.87 m (0.12 m in the
  // same lane, 0.71 m with pairs up to 8 m apart).
  EXPECT_LE(far.max_metric_translation_error_m, 1.0);
  EXPECT_LE(far.max_metric_rotation_error_deg, 1.5);
  const LocaliseOutcome near = Localise(2.5, true);
  ASSERT_GE(near.loop_distances.size(), 10u);
  for (double d : near.loop_distances) EXPECT_LE(d, 2.5 + 1.0);  // beside the query, within a frame
}

}  // namespace
}  // namespace loopdetect
