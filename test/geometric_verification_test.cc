#include "loopdetect/geometric_verification.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "loopdetect/core/random.h"
#include "loopdetect/errors.h"
#include "loopdetect/features.h"
#include "loopdetect/verification/epipolar.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;

const std::string kEurocDir = std::string(LOOPDETECT_TEST_DATA_DIR) + "/euroc_revisit/";

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a * b.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * kRadToDeg;
}

double VectorAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * kRadToDeg;
}

// world_T_camera of one EuRoC frame.
struct CameraPose {
  Eigen::Matrix3d R_wc;
  Eigen::Vector3d p_wc;
};

// Everything the real-image tests share, computed once: ORB(1000) features of left_img_0..3, a
// small vocabulary trained on them (k = 10, L = 3, seed fixed) and each image's direct index one
// level above the leaves. The vocabulary uses TF weighting: with only four training images many
// words occur in all of them, get IDF 0 and Transform drops their features from the direct index.
struct EurocFixture {
  std::vector<Features> features;
  Vocabulary vocabulary;
  std::vector<FeatureVector> direct_index;
  CameraIntrinsics intrinsics;
  cv::Mat camera_matrix, distortion;
  Eigen::Matrix4d T_BS = Eigen::Matrix4d::Identity();
  std::vector<CameraPose> poses;

  EurocFixture() {
    FeatureExtractorOptions extractor_options;
    extractor_options.num_features = 1000;
    const FeatureExtractor extractor(extractor_options);
    std::vector<std::vector<Descriptor256>> training;
    for (int i = 0; i < 4; ++i) {
      features.push_back(extractor.ExtractFromFile(kEurocDir + "left_img_" + std::to_string(i) + ".png"));
      training.push_back(features.back().descriptors);
    }
    VocabularyTrainOptions train;
    train.branching = 10;
    train.levels = 3;
    train.weighting = WeightingType::kTf;
    train.seed = 7;
    train.num_threads = 1;
    vocabulary = Vocabulary::Train(training, train);
    for (const Features& f : features) {
      BowVector bow;
      FeatureVector fv;
      vocabulary.Transform(f.descriptors, 1, &bow, &fv);
      direct_index.push_back(std::move(fv));
    }

    cv::FileStorage fs(kEurocDir + "sensorLeft.yaml", cv::FileStorage::READ);
    std::vector<double> k, d, t;
    fs["intrinsics"] >> k;
    fs["distortion_coefficients"] >> d;
    fs["T_BS"]["data"] >> t;
    intrinsics = {k.at(0), k.at(1), k.at(2), k.at(3)};
    camera_matrix = (cv::Mat_<double>(3, 3) << k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1);
    distortion = cv::Mat(d, true);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T_BS(r, c) = t.at(4 * r + c);

    std::ifstream csv(kEurocDir + "poses.csv");
    std::string line;
    while (std::getline(csv, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::replace(line.begin(), line.end(), ',', ' ');
      std::istringstream in(line);
      int index = 0;
      unsigned long long stamp = 0;
      double tx, ty, tz, qw, qx, qy, qz;
      in >> index >> stamp >> tx >> ty >> tz >> qw >> qx >> qy >> qz;
      const Eigen::Matrix3d R_wb = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
      const Eigen::Vector3d p_wb(tx, ty, tz);
      CameraPose pose;
      pose.R_wc = R_wb * T_BS.topLeftCorner<3, 3>();
      pose.p_wc = p_wb + R_wb * T_BS.topRightCorner<3, 1>();
      poses.push_back(pose);
    }
  }

  // Features of image i with keypoints undistorted to the pinhole model of `intrinsics`.
  Features Undistorted(int i) const {
    Features f = features[i];
    std::vector<cv::Point2f> in, out;
    for (const Keypoint& kp : f.keypoints) in.emplace_back(kp.x, kp.y);
    cv::undistortPoints(in, out, camera_matrix, distortion, cv::noArray(), camera_matrix);
    for (std::size_t j = 0; j < out.size(); ++j) {
      f.keypoints[j].x = out[j].x;
      f.keypoints[j].y = out[j].y;
    }
    return f;
  }
};

const EurocFixture& Euroc() {
  static const EurocFixture fixture;
  return fixture;
}

GeometricVerificationResult VerifyPair(const GeometricVerificationOptions& options, int query, int match) {
  const EurocFixture& e = Euroc();
  return GeometricVerifier(options).Verify(e.features[query], e.direct_index[query], e.features[match],
                                           e.direct_index[match]);
}

GeometricVerificationOptions WithMethod(MatchingMethod method) {
  GeometricVerificationOptions options;
  options.method = method;
  return options;
}

void ExpectAcceptsRevisitAndRejectsOtherPlaces(MatchingMethod method) {
  const GeometricVerificationOptions options = WithMethod(method);
  const GeometricVerificationResult revisit = VerifyPair(options, 0, 1);
  EXPECT_TRUE(revisit.verified);
  EXPECT_EQ(revisit.status, VerificationStatus::kOk);
  EXPECT_GE(revisit.num_inliers, 12);
  EXPECT_EQ(revisit.num_inliers, static_cast<int>(revisit.inliers.size()));
  EXPECT_GE(revisit.num_matches, revisit.num_inliers);
  EXPECT_FALSE(revisit.has_pose);  // no intrinsics given
  for (const auto& [q, m] : {std::pair{0, 2}, std::pair{1, 3}}) {
    const GeometricVerificationResult other = VerifyPair(options, q, m);
    EXPECT_FALSE(other.verified) << q << "-" << m << ": " << other.num_inliers << " inliers of "
                                 << other.num_matches << " matches";
    EXPECT_NE(other.status, VerificationStatus::kOk);
    EXPECT_LT(other.num_inliers, 12);
  }
}

TEST(GeometricVerification, DirectIndexMatchingAcceptsTheRealRevisitAndRejectsDifferentPlaces) {
  ExpectAcceptsRevisitAndRejectsOtherPlaces(MatchingMethod::kDirectIndex);
}

TEST(GeometricVerification, ExhaustiveMatchingAcceptsTheRealRevisitAndRejectsDifferentPlaces) {
  ExpectAcceptsRevisitAndRejectsOtherPlaces(MatchingMethod::kExhaustive);
}

TEST(GeometricVerification, DirectIndexMatchesOfTheRealRevisitAllShareAVocabularyNode) {
  const EurocFixture& e = Euroc();
  auto node_of = [](const FeatureVector& fv, std::size_t num_features) {
    std::vector<NodeId> node(num_features, kNoWord);
    for (std::size_t i = 0; i < fv.num_nodes(); ++i)
      for (const std::uint32_t* f = fv.begin_of(i); f != fv.end_of(i); ++f) node[*f] = fv.nodes[i];
    return node;
  };
  const std::vector<NodeId> query_node = node_of(e.direct_index[0], e.features[0].size());
  const std::vector<NodeId> match_node = node_of(e.direct_index[1], e.features[1].size());
  const std::vector<FeatureMatch> matches =
      GeometricVerifier().Match(e.features[0], e.direct_index[0], e.features[1], e.direct_index[1]);
  ASSERT_GE(matches.size(), 12u);
  std::vector<bool> match_used(e.features[1].size(), false);
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const FeatureMatch& m = matches[i];
    EXPECT_EQ(query_node[m.query_index], match_node[m.match_index]);
    EXPECT_NE(query_node[m.query_index], kNoWord);
    EXPECT_EQ(m.hamming, HammingDistance(e.features[0].descriptors[m.query_index],
                                         e.features[1].descriptors[m.match_index]));
    EXPECT_LE(m.hamming, 50);
    EXPECT_FALSE(match_used[m.match_index]) << "match feature " << m.match_index << " used twice";
    match_used[m.match_index] = true;
    if (i > 0) {
      EXPECT_LT(matches[i - 1].query_index, m.query_index);
    }
  }
}

TEST(GeometricVerification, LenientMatchingNeedsTheInlierRatioToRejectDifferentPlaces) {
  // With ratio 0.9 and 80 bits the different-place pairs get 40-70 matches, enough for RANSAC to
  // find 12+ chance inliers; the inlier ratio still separates them from the revisits.
  GeometricVerificationOptions options;
  options.ratio = 0.9;
  options.max_hamming = 80;
  options.min_inlier_ratio = 0.4;
  for (const auto& [q, m] : {std::pair{0, 1}, std::pair{2, 3}}) {
    const GeometricVerificationResult r = VerifyPair(options, q, m);
    EXPECT_TRUE(r.verified) << q << "-" << m << ": " << r.num_inliers << "/" << r.num_matches;
  }
  for (const auto& [q, m] : {std::pair{0, 2}, std::pair{1, 3}, std::pair{0, 3}, std::pair{1, 2}}) {
    const GeometricVerificationResult r = VerifyPair(options, q, m);
    EXPECT_FALSE(r.verified) << q << "-" << m << ": " << r.num_inliers << "/" << r.num_matches;
    EXPECT_EQ(r.status, VerificationStatus::kTooFewInliers);
  }
}

TEST(GeometricVerification, TheSameSeedGivesIdenticalInliersWhateverOpenCvsGlobalRngDoes) {
  GeometricVerificationOptions options;
  options.seed = 1234;
  const GeometricVerificationResult first = VerifyPair(options, 0, 1);
  cv::setRNGSeed(99);  // the global / thread-local OpenCV RNG must not matter
  for (int i = 0; i < 17; ++i) cv::theRNG().next();
  const GeometricVerificationResult second = VerifyPair(options, 0, 1);
  ASSERT_TRUE(first.verified);
  EXPECT_EQ(first.inliers, second.inliers);
  EXPECT_EQ(first.fundamental, second.fundamental);
  EXPECT_EQ(first.num_matches, second.num_matches);
}

TEST(GeometricVerification, ResultsDoNotDependOnOtherThreads) {
  const EurocFixture& e = Euroc();
  const Features undistorted0 = e.Undistorted(0), undistorted1 = e.Undistorted(1);
  const GeometricVerifier verifier{GeometricVerificationOptions{}};
  const GeometricVerificationResult reference =
      verifier.Verify(undistorted0, e.direct_index[0], undistorted1, e.direct_index[1], e.intrinsics);
  ASSERT_TRUE(reference.has_pose);
  std::vector<GeometricVerificationResult> results(4);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < results.size(); ++t) {
    threads.emplace_back([&, t] {
      cv::theRNG().state = 1000 + t;  // each thread's OpenCV RNG in a different state
      for (int repeat = 0; repeat < 3; ++repeat)
        results[t] = verifier.Verify(undistorted0, e.direct_index[0], undistorted1, e.direct_index[1], e.intrinsics);
    });
  }
  for (std::thread& t : threads) t.join();
  for (const GeometricVerificationResult& r : results) {
    EXPECT_EQ(r.inliers, reference.inliers);
    EXPECT_EQ(r.fundamental, reference.fundamental);
    EXPECT_EQ(r.rotation, reference.rotation);
    EXPECT_EQ(r.translation, reference.translation);
    EXPECT_EQ(r.pose_final_cost, reference.pose_final_cost);
  }
}

TEST(GeometricVerification, ThreadsInsideOneVerificationDoNotChangeItsResult) {
  const EurocFixture& e = Euroc();
  const Features undistorted0 = e.Undistorted(0), undistorted1 = e.Undistorted(1);
  for (const int ransacs : {3, 8}) {
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      GeometricVerificationOptions options;
      options.pose_essential_ransacs = ransacs;
      options.seed = seed;
      const GeometricVerificationResult reference = GeometricVerifier(options).Verify(
          undistorted0, e.direct_index[0], undistorted1, e.direct_index[1], e.intrinsics);
      ASSERT_TRUE(reference.has_pose);
      for (const int threads : {0, 2, 3}) {
        options.num_threads = threads;
        const GeometricVerificationResult r = GeometricVerifier(options).Verify(
            undistorted0, e.direct_index[0], undistorted1, e.direct_index[1], e.intrinsics);
        const std::string where = "ransacs " + std::to_string(ransacs) + " seed " + std::to_string(seed) +
                                  " threads " + std::to_string(threads);
        EXPECT_EQ(r.inliers, reference.inliers) << where;
        EXPECT_EQ(r.rotation, reference.rotation) << where;
        EXPECT_EQ(r.translation, reference.translation) << where;
        EXPECT_EQ(r.pose_initial_cost, reference.pose_initial_cost) << where;
        EXPECT_EQ(r.pose_final_cost, reference.pose_final_cost) << where;
        EXPECT_EQ(r.pose_iterations, reference.pose_iterations) << where;
        EXPECT_EQ(r.pose_num_cheiral, reference.pose_num_cheiral) << where;
      }
    }
  }
}

// Ground-truth relative pose of the revisit: query = img_0 (later), match = img_1 (98 s
// earlier); X_match = R X_query + t.
std::pair<Eigen::Matrix3d, Eigen::Vector3d> GroundTruthRevisitPose() {
  const EurocFixture& e = Euroc();
  const Eigen::Matrix3d R = e.poses[1].R_wc.transpose() * e.poses[0].R_wc;
  const Eigen::Vector3d t = e.poses[1].R_wc.transpose() * (e.poses[0].p_wc - e.poses[1].p_wc);
  return {R, t};
}

TEST(GeometricVerification, RelativeRotationOfTheRealRevisitMatchesGroundTruth) {
  const EurocFixture& e = Euroc();
  ASSERT_EQ(e.poses.size(), 4u);
  const auto [R_gt, t_gt] = GroundTruthRevisitPose();
  // The pose needs undistorted keypoints (EuRoC's k1 = -0.28): with the raw ones the rotation is
  // ~19 degrees off.
  const Features query = e.Undistorted(0), match = e.Undistorted(1);
  const GeometricVerifier verifier{GeometricVerificationOptions{}};
  const GeometricVerificationResult r =
      verifier.Verify(query, e.direct_index[0], match, e.direct_index[1], e.intrinsics);
  ASSERT_TRUE(r.verified);
  ASSERT_TRUE(r.has_pose);
  const double rotation_error = RotationAngleDeg(r.rotation, R_gt);
  const double translation_error = VectorAngleDeg(r.translation, t_gt);
  RecordProperty("rotation_error_deg", std::to_string(rotation_error));
  RecordProperty("translation_error_deg", std::to_string(translation_error));
  // The ground-truth rotation is 37.5 degrees. Over 200 RANSAC seeds the error stays below
  // 3.0 degrees (1.9 with seed 0).
  EXPECT_LT(rotation_error, 4.0) << "ground-truth relative rotation "
                                 << RotationAngleDeg(R_gt, Eigen::Matrix3d::Identity()) << " deg";
  // 0.41 m baseline against metres of depth: the direction of t is weakly constrained (3.0 deg
  // with seed 0, up to 17.6 deg over 200 seeds), but must not point elsewhere.
  EXPECT_LT(translation_error, 20.0);
  EXPECT_LE(r.pose_final_cost, r.pose_initial_cost);
  EXPECT_GT(r.pose_iterations, 0);
  EXPECT_NEAR(r.translation.norm(), 1.0, 1e-9);
  EXPECT_NEAR((r.rotation * r.rotation.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(r.rotation.determinant(), 1.0, 1e-9);
  EXPECT_GE(r.pose_num_cheiral, r.num_inliers * 9 / 10);
  Eigen::Matrix3d tx;
  tx << 0, -r.translation.z(), r.translation.y(), r.translation.z(), 0, -r.translation.x(), -r.translation.y(),
      r.translation.x(), 0;
  EXPECT_NEAR((r.essential - tx * r.rotation).norm(), 0.0, 1e-12);
}

TEST(GeometricVerification, PoseOfTheRealRevisitIsRobustToTheRansacSeed) {
  // With pose_essential_ransacs = 1 seeds 29 and 38 end more than 10 degrees off, and with 0
  // (E = K^T F K as the only start) a third of these seeds fail; the default must not.
  const EurocFixture& e = Euroc();
  const auto [R_gt, t_gt] = GroundTruthRevisitPose();
  const Features query = e.Undistorted(0), match = e.Undistorted(1);
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    GeometricVerificationOptions options;
    options.seed = seed;
    const GeometricVerificationResult r =
        GeometricVerifier(options).Verify(query, e.direct_index[0], match, e.direct_index[1], e.intrinsics);
    ASSERT_TRUE(r.has_pose) << "seed " << seed;
    EXPECT_LT(RotationAngleDeg(r.rotation, R_gt), 4.0) << "seed " << seed;
    EXPECT_LT(VectorAngleDeg(r.translation, t_gt), 20.0) << "seed " << seed;
    EXPECT_LE(r.pose_final_cost, r.pose_initial_cost) << "seed " << seed;
  }
}

// --- synthetic two-view geometry ------------------------------------------------------------

Descriptor256 RandomDescriptor(internal::Random* rng) {
  Descriptor256 d;
  for (std::uint64_t& w : d.words) w = rng->Next();
  return d;
}

double Gaussian(internal::Random* rng) {  // Box-Muller
  const double u1 = std::max(rng->Uniform(), 1e-300), u2 = rng->Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

struct SyntheticPair {
  Features query, match;
  CameraIntrinsics intrinsics{450.0, 452.0, 376.0, 240.0};
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  int num_true = 0;
};

// `points` random 3-D points (depth min_depth..max_depth in camera 1) seen by two cameras
// (X2 = R X1 + t), Gaussian pixel noise, plus `outliers` matches with shared descriptors but
// unrelated positions; query features 0..points-1 are the true ones, the match image's features
// are shuffled.
SyntheticPair MakeSyntheticPair(std::uint64_t seed, int points, int outliers,
                                const Eigen::Vector3d& t = Eigen::Vector3d(-1.0, 0.2, 0.3), double noise_px = 0.3,
                                double min_depth = 2.0, double max_depth = 5.0) {
  internal::Random rng(seed);
  SyntheticPair s;
  s.R = Eigen::AngleAxisd(12.0 / kRadToDeg, Eigen::Vector3d(0.2, 1.0, -0.3).normalized()).toRotationMatrix();
  s.t = t;
  const CameraIntrinsics& K = s.intrinsics;
  auto project = [&](const Eigen::Vector3d& X, Keypoint* kp) {
    if (X.z() <= 0.1) return false;
    kp->x = static_cast<float>(K.fx * X.x() / X.z() + K.cx + noise_px * Gaussian(&rng));
    kp->y = static_cast<float>(K.fy * X.y() / X.z() + K.cy + noise_px * Gaussian(&rng));
    return kp->x >= 0 && kp->x < 752 && kp->y >= 0 && kp->y < 480;
  };
  std::vector<Keypoint> match_keypoints;
  std::vector<Descriptor256> match_descriptors;
  while (s.num_true < points) {
    const Eigen::Vector3d X(-3.0 + 6.0 * rng.Uniform(), -2.0 + 4.0 * rng.Uniform(), min_depth + (max_depth - min_depth) * rng.Uniform());
    Keypoint a, b;
    if (!project(X, &a) || !project(s.R * X + s.t, &b)) continue;
    const Descriptor256 d = RandomDescriptor(&rng);
    s.query.keypoints.push_back(a);
    s.query.descriptors.push_back(d);
    match_keypoints.push_back(b);
    match_descriptors.push_back(d);
    ++s.num_true;
  }
  for (int i = 0; i < outliers; ++i) {
    Keypoint a, b;
    a.x = static_cast<float>(752 * rng.Uniform());
    a.y = static_cast<float>(480 * rng.Uniform());
    b.x = static_cast<float>(752 * rng.Uniform());
    b.y = static_cast<float>(480 * rng.Uniform());
    const Descriptor256 d = RandomDescriptor(&rng);
    s.query.keypoints.push_back(a);
    s.query.descriptors.push_back(d);
    match_keypoints.push_back(b);
    match_descriptors.push_back(d);
  }
  // Shuffle the match image (Fisher-Yates) so that match indices differ from query indices.
  std::vector<std::size_t> order(match_keypoints.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.Below(i)]);
  for (std::size_t i : order) {
    s.match.keypoints.push_back(match_keypoints[i]);
    s.match.descriptors.push_back(match_descriptors[i]);
  }
  s.query.image_width = s.match.image_width = 752;
  s.query.image_height = s.match.image_height = 480;
  return s;
}

TEST(GeometricVerification, SyntheticTwoViewPoseIsRecoveredAccurately) {
  // 12 degree rotation, 1.07 m baseline, points 2-5 m away, 0.3 px noise, 60 outliers among 360
  // matches. (With 4-10 m depth and a 0.6 m baseline the translation error under the same noise
  // reaches ~3 degrees: too little parallax, whatever the solver.)
  for (std::uint64_t data_seed : {3, 4, 5}) {
    const SyntheticPair s = MakeSyntheticPair(data_seed, 300, 60);
    GeometricVerificationOptions options;
    options.method = MatchingMethod::kExhaustive;
    const GeometricVerificationResult r =
        GeometricVerifier(options).Verify(s.query, {}, s.match, {}, s.intrinsics);
    ASSERT_TRUE(r.verified);
    EXPECT_EQ(r.num_matches, 360);  // identical descriptors: every feature finds its twin
    EXPECT_GE(r.num_inliers, 290);
    EXPECT_LE(r.num_inliers, 300 + 5);  // a few outliers may fall near their epipolar line
    ASSERT_TRUE(r.has_pose);
    EXPECT_LT(RotationAngleDeg(r.rotation, s.R), 0.5) << "data seed " << data_seed;
    EXPECT_LT(VectorAngleDeg(r.translation, s.t), 1.0) << "data seed " << data_seed;
    EXPECT_LE(r.pose_final_cost, r.pose_initial_cost);
    EXPECT_GE(r.pose_num_cheiral, 290);
    // Every inlier pairs a query feature with the match feature carrying the same descriptor.
    int true_inliers = 0;
    for (const FeatureMatch& m : r.inliers) {
      EXPECT_EQ(s.query.descriptors[m.query_index], s.match.descriptors[m.match_index]);
      EXPECT_EQ(m.hamming, 0);
      true_inliers += m.query_index < s.num_true;
    }
    EXPECT_GE(true_inliers, 290);
  }
}

// The pose covariance a back end weighs a loop with: symmetric positive definite, shrinking
// with more inliers, and consistent with the errors the pose really has (normalised estimation
// error squared, averaged over independent scenes, near the 5 degrees of freedom).
GeometricVerificationResult VerifyWithPose(const SyntheticPair& s) {
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kExhaustive;
  return GeometricVerifier(options).Verify(s.query, {}, s.match, {}, s.intrinsics);
}

TEST(GeometricVerification, PoseCovarianceIsPositiveDefiniteAndShrinksWithMoreInliers) {
  const GeometricVerificationResult few = VerifyWithPose(MakeSyntheticPair(11, 60, 0, Eigen::Vector3d(-1.0, 0.2, 0.3), 0.5));
  const GeometricVerificationResult many = VerifyWithPose(MakeSyntheticPair(11, 400, 0, Eigen::Vector3d(-1.0, 0.2, 0.3), 0.5));
  for (const GeometricVerificationResult* r : {&few, &many}) {
    ASSERT_TRUE(r->has_pose && r->has_pose_covariance);
    EXPECT_LT((r->pose_covariance - r->pose_covariance.transpose()).norm(), 1e-12 * r->pose_covariance.norm());
    using Matrix5d = Eigen::Matrix<double, 5, 5>;
    const Eigen::SelfAdjointEigenSolver<Matrix5d> eigen(r->pose_covariance);
    EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
    // The basis spans the plane orthogonal to the translation.
    EXPECT_NEAR((r->translation_basis.transpose() * r->translation).norm(), 0.0, 1e-12);
    EXPECT_NEAR((r->translation_basis.transpose() * r->translation_basis - Eigen::Matrix2d::Identity()).norm(), 0.0, 1e-12);
    // sigma is the noise put in (0.5 px on each coordinate of both points: the Sampson distance
    // of such a pair has about 0.5 px standard deviation).
    EXPECT_GT(r->pose_sigma_px, 0.3);
    EXPECT_LT(r->pose_sigma_px, 0.8);
  }
  // 400 against 60 inliers: about 6.7x less variance.
  EXPECT_LT(many.pose_covariance.trace(), 0.35 * few.pose_covariance.trace());
}

TEST(GeometricVerification, PoseCovarianceMatchesTheErrorsItPredicts) {
  double nees_sum = 0.0;
  int scenes = 0;
  for (std::uint64_t seed = 100; seed < 140; ++seed) {
    const SyntheticPair s = MakeSyntheticPair(seed, 150, 0, Eigen::Vector3d(-1.0, 0.2, 0.3), 0.5);
    const GeometricVerificationResult r = VerifyWithPose(s);
    ASSERT_TRUE(r.has_pose_covariance);
    // R_true = exp([e_r]x) R_hat; t_true / |t_true| = normalise(t_hat + B e_t) to first order.
    const Eigen::AngleAxisd delta(s.R * r.rotation.transpose());
    Eigen::Matrix<double, 5, 1> e;
    e.head<3>() = delta.angle() * delta.axis();
    e.tail<2>() = r.translation_basis.transpose() * s.t.normalized();
    nees_sum += e.dot(r.pose_covariance.ldlt().solve(e));
    ++scenes;
  }
  const double mean_nees = nees_sum / scenes;
  EXPECT_GT(mean_nees, 2.5);  // not overconfident by more than 2x, nor this pessimistic
  EXPECT_LT(mean_nees, 10.0);
}

// F = K^-T [t]x R(q) K^-1 for a quaternion of any norm, built independently of SampsonResidual.
Eigen::Matrix3d FundamentalOf(const CameraIntrinsics& K, const double* q, const double* t) {
  const Eigen::Matrix3d R = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  Eigen::Matrix3d tx;
  tx << 0.0, -t[2], t[1], t[2], 0.0, -t[0], -t[1], t[0], 0.0;
  Eigen::Matrix3d k;
  k << K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0;
  return k.inverse().transpose() * tx * R * k.inverse();
}

TEST(PoseRefinementCost, AnalyticSampsonJacobianMatchesCentralDifferences) {
  CameraIntrinsics K;
  K.fx = 718.9;
  K.fy = 707.1;
  K.cx = 607.2;
  K.cy = 185.2;
  internal::Random rng(7);
  const auto uniform = [&rng](double lo, double hi) { return lo + (hi - lo) * rng.Uniform(); };
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    double q[4], t[3];
    for (double& v : q) v = uniform(-1.0, 1.0);
    for (double& v : t) v = uniform(-1.0, 1.0);
    for (double& v : q) v *= 1.0 + 0.5 * trial / 200.0;  // quaternions away from unit norm too
    const Eigen::Vector2d p1(uniform(0.0, 1241.0), uniform(0.0, 376.0));
    const Eigen::Vector2d p2(uniform(0.0, 1241.0), uniform(0.0, 376.0));
    const internal::SampsonPoint point(K, p1, p2);
    double dq[4], dt[3];
    const double r = internal::SampsonResidual(point, q, t, dq, dt);
    const double expected = internal::SampsonDistance(FundamentalOf(K, q, t), p1, p2);
    if (!std::isfinite(expected)) continue;
    ++checked;
    EXPECT_NEAR(r, expected, 1e-9 * (1.0 + std::abs(expected))) << "trial " << trial;
    EXPECT_EQ(internal::SampsonResidual(point, q, t, nullptr, nullptr), r);
    const double h = 1e-6;
    for (int i = 0; i < 7; ++i) {
      double qp[4] = {q[0], q[1], q[2], q[3]}, qm[4] = {q[0], q[1], q[2], q[3]};
      double tp[3] = {t[0], t[1], t[2]}, tm[3] = {t[0], t[1], t[2]};
      if (i < 4) {
        qp[i] += h;
        qm[i] -= h;
      } else {
        tp[i - 4] += h;
        tm[i - 4] -= h;
      }
      const double numeric = (internal::SampsonDistance(FundamentalOf(K, qp, tp), p1, p2) -
                              internal::SampsonDistance(FundamentalOf(K, qm, tm), p1, p2)) / (2.0 * h);
      const double analytic = i < 4 ? dq[i] : dt[i - 4];
      EXPECT_NEAR(analytic, numeric, 1e-5 * (1.0 + std::abs(numeric))) << "trial " << trial << " parameter " << i;
    }
  }
  EXPECT_GT(checked, 190);
}

TEST(GeometricVerification, ZeroCeresIterationsReportsTheBestUnrefinedStart) {
  const SyntheticPair s = MakeSyntheticPair(11, 200, 20);
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kExhaustive;
  options.ceres_max_iterations = 0;
  const GeometricVerificationResult unrefined = GeometricVerifier(options).Verify(s.query, {}, s.match, {}, s.intrinsics);
  options.ceres_max_iterations = 50;
  const GeometricVerificationResult refined = GeometricVerifier(options).Verify(s.query, {}, s.match, {}, s.intrinsics);
  ASSERT_TRUE(unrefined.has_pose);
  ASSERT_TRUE(refined.has_pose);
  EXPECT_EQ(unrefined.pose_iterations, 0);
  EXPECT_EQ(unrefined.pose_initial_cost, unrefined.pose_final_cost);
  EXPECT_GT(refined.pose_iterations, 0);
  EXPECT_LE(refined.pose_final_cost, unrefined.pose_final_cost);
  EXPECT_LE(refined.pose_final_cost, refined.pose_initial_cost);
}

TEST(GeometricVerification, RandomCorrespondencesAreRejectedWithTooFewInliers) {
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    const SyntheticPair s = MakeSyntheticPair(500 + seed, 0, 30);  // 30 matches, no geometry
    const GeometricVerificationResult r =
        GeometricVerifier(WithMethod(MatchingMethod::kExhaustive)).Verify(s.query, {}, s.match, {}, s.intrinsics);
    EXPECT_EQ(r.num_matches, 30);
    EXPECT_FALSE(r.verified) << r.num_inliers << " inliers";
    EXPECT_EQ(r.status, VerificationStatus::kTooFewInliers);
    EXPECT_LT(r.num_inliers, 12);
    EXPECT_GE(r.num_inliers, 7);  // RANSAC always explains a 7-point sample
    EXPECT_FALSE(r.has_pose);
    EXPECT_EQ(static_cast<int>(r.inliers.size()), r.num_inliers);
  }
}

TEST(GeometricVerification, PoseIsNotEstimatedWhenDisabled) {
  const SyntheticPair s = MakeSyntheticPair(5, 100, 0);
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kExhaustive;
  options.estimate_pose = false;
  const GeometricVerificationResult r = GeometricVerifier(options).Verify(s.query, {}, s.match, {}, s.intrinsics);
  EXPECT_TRUE(r.verified);
  EXPECT_FALSE(r.has_pose);
  EXPECT_EQ(r.rotation, Eigen::Matrix3d::Identity());
  EXPECT_EQ(r.translation, Eigen::Vector3d::Zero());
  EXPECT_EQ(r.essential, Eigen::Matrix3d::Zero());
  EXPECT_EQ(r.pose_iterations, 0);
}

// --- matching rules on hand-made descriptors -------------------------------------------------

Descriptor256 WithBitsSet(const Descriptor256& base, int first, int count) {
  Descriptor256 d = base;
  for (int i = first; i < first + count; ++i) d.words[i >> 6] ^= std::uint64_t{1} << (i & 63);
  return d;
}

Features MakeFeatures(const std::vector<Descriptor256>& descriptors) {
  Features f;
  f.descriptors = descriptors;
  f.keypoints.resize(descriptors.size());
  return f;
}

// One node holding every feature: direct-index matching then equals exhaustive matching.
FeatureVector SingleNode(std::size_t n) {
  FeatureVector fv;
  if (n == 0) return fv;
  fv.nodes = {5};
  fv.offsets = {0, static_cast<std::uint32_t>(n)};
  for (std::uint32_t i = 0; i < n; ++i) fv.feature_indices.push_back(i);
  return fv;
}

TEST(GeometricVerificationMatching, RatioTestRejectsAmbiguousMatches) {
  const Descriptor256 base{};
  // Query 0: candidates at 10 and 12 bits -> 10 > 0.6 * 12, rejected.
  // Query 1: candidates at 5 and 17 bits -> 5 <= 0.6 * 17, kept.
  const Features match = MakeFeatures({WithBitsSet(base, 0, 10), WithBitsSet(base, 100, 12)});
  const Features query = MakeFeatures({base, WithBitsSet(base, 0, 5)});
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kExhaustive;
  const std::vector<FeatureMatch> m = GeometricVerifier(options).Match(query, {}, match, {});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], (FeatureMatch{1, 0, 5}));
}

TEST(GeometricVerificationMatching, MaxHammingRejectsDistantMatches) {
  const Descriptor256 base{};
  const Features query = MakeFeatures({base});
  const Features match = MakeFeatures({WithBitsSet(base, 0, 51)});
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kExhaustive;
  EXPECT_TRUE(GeometricVerifier(options).Match(query, {}, match, {}).empty());
  options.max_hamming = 51;
  EXPECT_EQ(GeometricVerifier(options).Match(query, {}, match, {}).size(), 1u);
}

TEST(GeometricVerificationMatching, AMatchFeatureClaimedTwiceKeepsTheCloserQueryFeature) {
  const Descriptor256 base{};
  const Features match = MakeFeatures({base});
  const Features query = MakeFeatures({WithBitsSet(base, 0, 9), WithBitsSet(base, 50, 3), WithBitsSet(base, 90, 3)});
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kDirectIndex;
  const std::vector<FeatureMatch> m =
      GeometricVerifier(options).Match(query, SingleNode(3), match, SingleNode(1));
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], (FeatureMatch{1, 0, 3}));  // 3 bits beats 9; on the 3-3 tie the lower index stays
}

TEST(GeometricVerificationMatching, MutualCheckRequiresTheQueryToBeTheMatchFeaturesBest) {
  const Descriptor256 base{};
  // Query 0's best is match 0 (20 bits; match 1 is 24), but match 0's best is query 1 (4 bits),
  // whose own best is match 1 (0 bits).
  const Features query = MakeFeatures({WithBitsSet(base, 0, 20), WithBitsSet(base, 100, 4)});
  const Features match = MakeFeatures({base, WithBitsSet(base, 100, 4)});
  GeometricVerificationOptions options;
  options.method = MatchingMethod::kExhaustive;
  options.ratio = 1.0;
  std::vector<FeatureMatch> m = GeometricVerifier(options).Match(query, {}, match, {});
  EXPECT_EQ(m.size(), 2u);
  options.mutual = true;
  m = GeometricVerifier(options).Match(query, {}, match, {});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], (FeatureMatch{1, 1, 0}));
}

TEST(GeometricVerificationMatching, DirectIndexComparesOnlyFeaturesUnderTheSameNode) {
  const Descriptor256 base{};
  const Features query = MakeFeatures({base, WithBitsSet(base, 0, 40)});
  const Features match = MakeFeatures({WithBitsSet(base, 0, 40), base});
  FeatureVector query_fv, match_fv;
  // Query 0 and match 0 share node 3 (40 bits apart); the identical pair (query 0, match 1) does
  // not share a node. Query 1 (node 7) and match 1 (node 8) share nothing.
  query_fv.nodes = {3, 7};
  query_fv.offsets = {0, 1, 2};
  query_fv.feature_indices = {0, 1};
  match_fv.nodes = {3, 8};
  match_fv.offsets = {0, 1, 2};
  match_fv.feature_indices = {0, 1};
  const std::vector<FeatureMatch> m = GeometricVerifier().Match(query, query_fv, match, match_fv);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], (FeatureMatch{0, 0, 40}));
}

// --- bad inputs and options ------------------------------------------------------------------

TEST(GeometricVerification, EmptyFeaturesAreRejectedWithTooFewMatches) {
  const EurocFixture& e = Euroc();
  for (MatchingMethod method : {MatchingMethod::kDirectIndex, MatchingMethod::kExhaustive}) {
    const GeometricVerifier verifier(WithMethod(method));
    for (const GeometricVerificationResult& r :
         {verifier.Verify(Features{}, {}, Features{}, {}), verifier.Verify(e.features[0], e.direct_index[0], Features{}, {}),
          verifier.Verify(Features{}, {}, e.features[1], e.direct_index[1], e.intrinsics)}) {
      EXPECT_FALSE(r.verified);
      EXPECT_EQ(r.status, VerificationStatus::kTooFewMatches);
      EXPECT_EQ(ToString(r.status), "too_few_matches");
      EXPECT_EQ(r.num_matches, 0);
      EXPECT_EQ(r.num_inliers, 0);
      EXPECT_TRUE(r.inliers.empty());
      EXPECT_EQ(r.fundamental, Eigen::Matrix3d::Zero());
      EXPECT_FALSE(r.has_pose);
    }
  }
}

TEST(GeometricVerification, DirectIndexWithOutOfRangeFeatureIndicesThrowsInvalidArgumentError) {
  const EurocFixture& e = Euroc();
  const GeometricVerifier verifier;
  FeatureVector bad = e.direct_index[1];
  bad.feature_indices.back() = static_cast<std::uint32_t>(e.features[1].size());
  EXPECT_THROW(verifier.Verify(e.features[0], e.direct_index[0], e.features[1], bad), InvalidArgumentError);
  // The direct index of another image with more features than this one.
  Features fewer = e.features[0];
  fewer.keypoints.resize(10);
  fewer.descriptors.resize(10);
  EXPECT_THROW(verifier.Verify(fewer, e.direct_index[0], e.features[1], e.direct_index[1]), InvalidArgumentError);
  // Malformed offsets.
  FeatureVector short_offsets = e.direct_index[1];
  short_offsets.offsets.pop_back();
  EXPECT_THROW(verifier.Verify(e.features[0], e.direct_index[0], e.features[1], short_offsets), InvalidArgumentError);
  // Exhaustive matching ignores the direct indices.
  EXPECT_NO_THROW(GeometricVerifier(WithMethod(MatchingMethod::kExhaustive))
                      .Verify(e.features[0], e.direct_index[0], e.features[1], bad));
}

TEST(GeometricVerification, InconsistentFeaturesOrIntrinsicsThrowInvalidArgumentError) {
  const EurocFixture& e = Euroc();
  const GeometricVerifier verifier;
  Features broken = e.features[0];
  broken.keypoints.pop_back();
  EXPECT_THROW(verifier.Verify(broken, e.direct_index[0], e.features[1], e.direct_index[1]), InvalidArgumentError);
  EXPECT_THROW(verifier.Verify(e.features[0], e.direct_index[0], e.features[1], e.direct_index[1], CameraIntrinsics{}),
               InvalidArgumentError);
}

TEST(GeometricVerification, NoneMethodAcceptsWithoutChecking) {
  const GeometricVerificationResult r =
      GeometricVerifier(WithMethod(MatchingMethod::kNone)).Verify(Features{}, {}, Features{}, {});
  EXPECT_TRUE(r.verified);
  EXPECT_EQ(r.status, VerificationStatus::kSkipped);
  EXPECT_EQ(r.num_matches, -1);
  EXPECT_EQ(r.num_inliers, -1);
  EXPECT_FALSE(r.has_pose);
}

TEST(GeometricVerification, OptionsCheckListsEveryBadField) {
  GeometricVerificationOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_hamming = 300;
  options.ratio = 0.0;
  options.ransac_threshold_px = -1.0;
  options.ransac_confidence = 1.0;
  options.ransac_max_iterations = 0;
  options.min_inliers = 7;
  options.min_inlier_ratio = 1.5;
  options.pose_essential_ransacs = -1;
  options.ceres_max_iterations = -1;
  options.pose_loss_scale_px = 0.0;
  options.num_threads = -1;
  try {
    options.Check();
    FAIL() << "expected InvalidArgumentError";
  } catch (const InvalidArgumentError& error) {
    const std::string message = error.what();
    for (const char* field : {"max_hamming", "ratio", "ransac_threshold_px", "ransac_confidence",
                              "ransac_max_iterations", "min_inliers", "min_inlier_ratio", "pose_essential_ransacs",
                              "ceres_max_iterations", "pose_loss_scale_px", "num_threads"})
      EXPECT_NE(message.find(field), std::string::npos) << field << " missing from: " << message;
  }
  EXPECT_THROW(GeometricVerifier{options}, InvalidArgumentError);
}

TEST(GeometricVerification, MatchingMethodNamesRoundTrip) {
  for (MatchingMethod m : {MatchingMethod::kDirectIndex, MatchingMethod::kExhaustive, MatchingMethod::kNone})
    EXPECT_EQ(ParseMatchingMethod(ToString(m)), m);
  EXPECT_EQ(ParseMatchingMethod("Direct-Index"), MatchingMethod::kDirectIndex);
  EXPECT_THROW(ParseMatchingMethod("bruteforce"), InvalidArgumentError);
}

// Not a test: prints matches / inliers of every pair, the pose error with raw and undistorted
// keypoints, and median times on the 0-1 revisit (Match only, Verify without and with pose),
// direct index vs exhaustive. Run with
//   ./loopdetect_tests --gtest_also_run_disabled_tests --gtest_filter='*MedianVerifyTime*'.
TEST(GeometricVerificationBenchmark, DISABLED_MedianVerifyTime) {
  const EurocFixture& e = Euroc();
  for (int i = 0; i < 4; ++i) std::cout << "img " << i << ": " << e.features[i].size() << " features, "
                                        << e.direct_index[i].num_nodes() << " direct-index nodes\n";
  for (MatchingMethod method : {MatchingMethod::kDirectIndex, MatchingMethod::kExhaustive}) {
    for (const auto& [a, b] : {std::pair{0, 1}, std::pair{2, 3}, std::pair{0, 2}, std::pair{1, 3}, std::pair{0, 3},
                               std::pair{1, 2}}) {
      const GeometricVerificationResult r = VerifyPair(WithMethod(method), a, b);
      std::cout << ToString(method) << " " << a << "-" << b << ": " << r.num_matches << " matches, " << r.num_inliers
                << " inliers, " << ToString(r.status) << "\n";
    }
  }
  {
    const auto [R_gt, t_gt] = GroundTruthRevisitPose();
    for (bool undistort : {false, true}) {
      GeometricVerificationOptions options;
      for (int iters : {0, 50}) {
        options.ceres_max_iterations = iters;
        const GeometricVerificationResult r = GeometricVerifier(options).Verify(
            undistort ? e.Undistorted(0) : e.features[0], e.direct_index[0],
            undistort ? e.Undistorted(1) : e.features[1], e.direct_index[1], e.intrinsics);
        std::cout << (undistort ? "undistorted" : "raw") << " ceres_iters " << iters << ": inliers " << r.num_inliers
                  << ", rotation error " << RotationAngleDeg(r.rotation, R_gt) << " deg (gt "
                  << RotationAngleDeg(R_gt, Eigen::Matrix3d::Identity()) << "), translation error "
                  << VectorAngleDeg(r.translation, t_gt) << " deg, cost " << r.pose_initial_cost << " -> "
                  << r.pose_final_cost << " in " << r.pose_iterations << " iterations\n";
      }
    }
  }
  const Features q = e.Undistorted(0), m = e.Undistorted(1);
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  for (MatchingMethod method : {MatchingMethod::kDirectIndex, MatchingMethod::kExhaustive}) {
    std::vector<double> match_ms;
    const GeometricVerifier matcher(WithMethod(method));
    for (int i = 0; i < 101; ++i) {
      const auto start = std::chrono::steady_clock::now();
      const std::vector<FeatureMatch> matches = matcher.Match(q, e.direct_index[0], m, e.direct_index[1]);
      match_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    }
    std::cout << ToString(method) << " Match only: median " << median(match_ms) << " ms\n";
    for (bool with_pose : {false, true}) {
      const GeometricVerifier verifier(WithMethod(method));
      std::vector<double> ms;
      GeometricVerificationResult r;
      for (int i = 0; i < 101; ++i) {
        const auto start = std::chrono::steady_clock::now();
        r = with_pose ? verifier.Verify(q, e.direct_index[0], m, e.direct_index[1], e.intrinsics)
                      : verifier.Verify(q, e.direct_index[0], m, e.direct_index[1]);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      }
      std::cout << ToString(method) << (with_pose ? " Verify +pose" : " Verify      ") << ": median " << median(ms)
                << " ms, " << r.num_matches << " matches, " << r.num_inliers << " inliers\n";
    }
  }
}

}  // namespace
}  // namespace loopdetect
