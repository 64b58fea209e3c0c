// The embedding API: caller-chosen keyframe ids, add-only and query-only calls, the options a
// checkpoint records, the OpenCV adapters.
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "loopdetect/config.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/opencv_adapters.h"
#include "test/demo_sequence.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::Demo;

// The shipped demo settings (24 loops on the demo), so that every test below has loops to check.
LoopDetectorOptions SampleOptions() {
  return LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml").detector;
}

LoopDetector MakeDetector(const LoopDetectorOptions& o) { return LoopDetector(Demo().vocabulary, o, {}, Demo().dataset.intrinsics()); }

double Time(std::size_t i) { return Demo().dataset.frame(i).timestamp_s; }
KeyframeId IdOf(std::size_t i) { return 1000 + 7 * static_cast<KeyframeId>(i); }

void ExpectSameDecision(const DetectionResult& a, const DetectionResult& b, std::size_t i) {
  EXPECT_EQ(a.status, b.status) << i;
  EXPECT_EQ(a.match, b.match) << i;
  EXPECT_EQ(a.candidate, b.candidate) << i;
  EXPECT_EQ(a.score, b.score) << i;
  EXPECT_EQ(a.verification.inliers, b.verification.inliers) << i;
  EXPECT_EQ(a.verification.rotation, b.verification.rotation) << i;
}

TEST(KeyframeApi, CallerIdsNameQueryAndMatchAndSurviveSaveAndLoad) {
  const LoopDetectorOptions o = SampleOptions();
  const std::size_t n = Demo().dataset.size(), half = n / 2;
  LoopDetector plain = MakeDetector(o);
  std::vector<DetectionResult> reference;
  for (std::size_t i = 0; i < n; ++i) reference.push_back(plain.Process(Demo().features[i], Time(i)));

  test::TempDir dir;
  {
    LoopDetector first = MakeDetector(o);
    for (std::size_t i = 0; i < half; ++i) {
      const DetectionResult r = first.ProcessKeyframe(IdOf(i), Demo().features[i], Time(i));
      ExpectSameDecision(r, reference[i], i);
      EXPECT_EQ(r.query_id, IdOf(i));
    }
    first.Save(dir.file("keyframes.ldck"));
  }
  LoopDetector resumed = LoopDetector::Load(dir.file("keyframes.ldck"), Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
  for (std::size_t i = 0; i < half; ++i) {
    EXPECT_EQ(resumed.keyframe_id(static_cast<FrameId>(i)), IdOf(i));
    EXPECT_EQ(resumed.FrameOfKeyframe(IdOf(i)), static_cast<std::int64_t>(i));
    EXPECT_EQ(resumed.result(static_cast<FrameId>(i)).query_id, IdOf(i));
  }
  EXPECT_EQ(resumed.FrameOfKeyframe(IdOf(0) + 1), -1);
  int loops = 0;
  for (std::size_t i = half; i < n; ++i) {
    const DetectionResult r = resumed.ProcessKeyframe(IdOf(i), Demo().features[i], Time(i));
    ExpectSameDecision(r, reference[i], i);
    if (r.match >= 0) {
      EXPECT_EQ(r.match_id, IdOf(static_cast<std::size_t>(r.match))) << i;
      ++loops;
    } else {
      EXPECT_EQ(r.match_id, -1) << i;
    }
  }
  EXPECT_GT(loops, 10);  // the demo's loops are in its second half
}

TEST(KeyframeApi, IdsMustBeUniqueAndNonNegative) {
  LoopDetector d = MakeDetector(SampleOptions());
  d.ProcessKeyframe(5, Demo().features[0], Time(0));
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>([&] { d.ProcessKeyframe(5, Demo().features[1], Time(1)); },
                                                     {"keyframe id 5 is already taken (frame 0)"}));
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>([&] { d.AddKeyframe(-2, Demo().features[1], Time(1)); },
                                                     {"keyframe id -2 is negative"}));
  d.Process(Demo().features[1], Time(1));  // frame 1 gets id 1
  d.AddKeyframe(1000, Demo().features[2], Time(2));
  EXPECT_EQ(d.keyframe_id(1), 1);
  // Frame 3 would get id 3 automatically; 3 is free, but 1000 is not.
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>([&] { d.AddKeyframe(1000, Demo().features[3], Time(3)); }, {"1000"}));
  EXPECT_EQ(d.num_frames(), 3u);  // the refused calls added nothing
}

// Query-only never changes the detector: its checkpoint is byte-identical before and after
// queries, and a query gives the decision Process() gives the same frame.
TEST(KeyframeApi, QueryDecidesLikeProcessAndChangesNothing) {
  LoopDetectorOptions o = SampleOptions();
  o.confirm_window = 0;  // a query has no next frame to confirm it
  const std::size_t n = Demo().dataset.size();
  LoopDetector queried = MakeDetector(o);
  LoopDetector processed = MakeDetector(o);
  test::TempDir dir;
  int loops = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool check = i % 4 == 0 || (i > 300 && i % 2 == 0);
    DetectionResult q;
    if (check) {
      const bool compare_files = i % 25 == 0 || (i > 330 && i % 10 == 0);  // saving is the slow part
      if (compare_files) queried.Save(dir.file("before.ldck"));
      const std::size_t entries = queried.index().num_entries();
      q = queried.Query(Demo().features[i], Time(i));
      EXPECT_EQ(queried.index().num_entries(), entries);
      EXPECT_EQ(queried.num_frames(), i);
      if (compare_files) {
        queried.Save(dir.file("after.ldck"));
        ASSERT_EQ(test::ReadText(dir.file("before.ldck")), test::ReadText(dir.file("after.ldck"))) << i;
      }
      EXPECT_EQ(q.query_id, -1);
    }
    const DetectionResult p = processed.Process(Demo().features[i], Time(i));
    if (check) {
      ExpectSameDecision(q, p, i);
      EXPECT_EQ(q.consistent_entries, p.consistent_entries) << i;
      loops += q.status == DetectionStatus::kLoop;
    }
    queried.Process(Demo().features[i], Time(i));
  }
  EXPECT_GT(loops, 5);
  EXPECT_EQ(queried.index().size(), processed.index().size());
}

// A keyframe added without a query is a candidate for later queries and is never a query itself.
// With k = 0 the decisions do not depend on earlier queries (only on the database and the
// previous frame), so queries after add-only keyframes decide as if every frame had been
// processed.
TEST(KeyframeApi, AddOnlyKeyframesAreCandidatesButNotQueries) {
  LoopDetectorOptions o = SampleOptions();
  o.k = 0;
  o.confirm_window = 0;
  const std::size_t n = Demo().dataset.size(), added = 250;
  LoopDetector all = MakeDetector(o);
  LoopDetector keyframes = MakeDetector(o);
  int loops_into_added = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const DetectionResult reference = all.Process(Demo().features[i], Time(i));
    if (i < added) {
      keyframes.AddKeyframe(IdOf(i), Demo().features[i], Time(i));
      EXPECT_EQ(keyframes.result(static_cast<FrameId>(i)).status, DetectionStatus::kNotQueried);
      continue;
    }
    const DetectionResult r = keyframes.ProcessKeyframe(IdOf(i), Demo().features[i], Time(i));
    ExpectSameDecision(r, reference, i);
    if (r.status == DetectionStatus::kLoop && r.match < static_cast<std::int64_t>(added)) {
      EXPECT_EQ(r.match_id, IdOf(static_cast<std::size_t>(r.match)));
      ++loops_into_added;
    }
  }
  EXPECT_GT(loops_into_added, 5);
  for (const DetectionResult& r : keyframes.loops()) EXPECT_GE(r.query, added);
}

TEST(KeyframeApi, CheckpointRecordsItsOptionsAndRefusesOthers) {
  test::TempDir dir;
  LoopDetectorOptions o = SampleOptions();
  {
    LoopDetector d = MakeDetector(o);
    for (std::size_t i = 0; i < 5; ++i) d.Process(Demo().features[i], Time(i));
    d.Save(dir.file("state.ldck"));
  }
  const auto saved = LoopDetector::SavedOptions(dir.file("state.ldck"));
  auto value = [&](const std::string& key) {
    for (const auto& [k, v] : saved)
      if (k == key) return v;
    return std::string("(missing)");
  };
  EXPECT_EQ(value("detector.alpha"), "0.3");
  EXPECT_EQ(value("verification.min_inliers"), std::to_string(o.verification.min_inliers));
  EXPECT_EQ(std::stod(value("camera.fx")), Demo().dataset.intrinsics()->fx);
  EXPECT_EQ(value("verification.num_threads"), "(missing)");  // results do not depend on it

  LoopDetectorOptions other = o;
  other.alpha = 0.5;
  other.verification.min_inliers = o.verification.min_inliers + 1;
  EXPECT_TRUE(test::ThrowsWith<FormatError>(
      [&] { LoopDetector::Load(dir.file("state.ldck"), Demo().vocabulary, other, {}, Demo().dataset.intrinsics()); },
      {dir.file("state.ldck"), "other options", "detector.alpha: saved 0.3, given 0.5",
       "verification.min_inliers: saved " + std::to_string(o.verification.min_inliers)}));
  FeatureExtractorOptions features;
  features.num_features = 500;
  EXPECT_TRUE(test::ThrowsWith<FormatError>(
      [&] { LoopDetector::Load(dir.file("state.ldck"), Demo().vocabulary, o, features, Demo().dataset.intrinsics()); },
      {"features.num_features: saved 1000, given 500"}));
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(dir.file("state.ldck"), Demo().vocabulary, o); },
                                            {"camera: saved (absent), given none"}));
  LoopDetectorOptions threads = o;
  threads.verification.num_threads = 2;
  EXPECT_EQ(LoopDetector::Load(dir.file("state.ldck"), Demo().vocabulary, threads, {}, Demo().dataset.intrinsics()).num_frames(), 5u);
}

TEST(OpenCvAdapters, RoundTripAndRejectWrongDescriptors) {
  const Features& f = Demo().features[10];
  const std::vector<cv::KeyPoint> keypoints = ToOpenCvKeypoints(f);
  const cv::Mat descriptors = ToOpenCvDescriptors(f);
  ASSERT_EQ(descriptors.rows, static_cast<int>(f.size()));
  const Features back = FeaturesFromOpenCv(keypoints, descriptors, cv::Size(f.image_width, f.image_height));
  ASSERT_EQ(back.size(), f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_EQ(back.descriptors[i], f.descriptors[i]);
    EXPECT_EQ(back.keypoints[i].x, f.keypoints[i].x);
    EXPECT_EQ(back.keypoints[i].octave, f.keypoints[i].octave);
    // Row i of the Mat holds descriptor i's bytes in ORB's order.
    EXPECT_EQ(descriptors.at<std::uint8_t>(static_cast<int>(i), 3), f.descriptors[i].Byte(3));
  }
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>(
      [&] { FeaturesFromOpenCv(keypoints, cv::Mat(descriptors.rows, 64, CV_8UC1), cv::Size(10, 10)); }, {"64 columns"}));
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>(
      [&] { FeaturesFromOpenCv(keypoints, cv::Mat(descriptors.rows, 32, CV_32FC1), cv::Size(10, 10)); }, {"CV_8UC1"}));
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>(
      [&] { FeaturesFromOpenCv(keypoints, descriptors.rowRange(0, 3), cv::Size(10, 10)); }, {"descriptor rows"}));
}

// Distorted keypoints are mapped to the pinhole camera: a point projected through the
// distortion model (cv::projectPoints, the oracle) comes back at its pinhole position.
TEST(OpenCvAdapters, UndistortsKeypointsWithTheCameraModel) {
  KeypointUndistortion u;
  u.distortion = {-0.28, 0.07, 0.0002, -0.0001};
  u.distorted_intrinsics = {458.654, 457.296, 367.215, 248.375};
  u.intrinsics = u.distorted_intrinsics;
  const std::vector<cv::Point3d> points = {{0.3, -0.2, 1.0}, {-0.5, 0.4, 1.0}, {0.0, 0.0, 1.0}, {0.6, 0.35, 1.0}};
  std::vector<cv::Point2d> distorted;
  const cv::Matx33d K(u.intrinsics.fx, 0, u.intrinsics.cx, 0, u.intrinsics.fy, u.intrinsics.cy, 0, 0, 1);
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, u.distortion, distorted);
  std::vector<cv::KeyPoint> keypoints;
  for (const cv::Point2d& p : distorted) keypoints.emplace_back(cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)), 31.f);
  const Features f = FeaturesFromOpenCv(keypoints, cv::Mat::zeros(4, 32, CV_8UC1), cv::Size(752, 480), u);
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_NEAR(f.keypoints[i].x, u.intrinsics.fx * points[i].x + u.intrinsics.cx, 0.05) << i;
    EXPECT_NEAR(f.keypoints[i].y, u.intrinsics.fy * points[i].y + u.intrinsics.cy, 0.05) << i;
    EXPECT_EQ(f.keypoints[i].size, 31.f);
  }
  KeypointUndistortion bad = u;
  bad.distortion = {0.1, 0.2, 0.3};
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>(
      [&] { FeaturesFromOpenCv(keypoints, cv::Mat::zeros(4, 32, CV_8UC1), cv::Size(752, 480), bad); }, {"4, 5 or 8 coefficients"}));
}

// A checkpoint without features keeps a hash per frame; loading it with the frames' features
// continues exactly, with other features it is refused, without a source it says what it needs.
TEST(CompactCheckpoint, LoadsWithTheFeaturesGivenAgainAndRefusesOthers) {
  const LoopDetectorOptions o = SampleOptions();
  const std::size_t n = Demo().dataset.size(), half = 300;
  LoopDetector reference = MakeDetector(o);
  std::vector<DetectionResult> expected;
  for (std::size_t i = 0; i < n; ++i) expected.push_back(reference.Process(Demo().features[i], Time(i)));
  test::TempDir dir;
  {
    LoopDetector d = MakeDetector(o);
    for (std::size_t i = 0; i < half; ++i) d.Process(Demo().features[i], Time(i));
    d.Save(dir.file("full.ldck"));
    CheckpointOptions compact;
    compact.store_features = false;
    d.Save(dir.file("compact.ldck"), compact);
  }
  EXPECT_TRUE(LoopDetector::CheckpointHasFeatures(dir.file("full.ldck")));
  EXPECT_FALSE(LoopDetector::CheckpointHasFeatures(dir.file("compact.ldck")));
  EXPECT_LT(3 * test::ReadText(dir.file("compact.ldck")).size(), test::ReadText(dir.file("full.ldck")).size());
  const auto intrinsics = Demo().dataset.intrinsics();
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(dir.file("compact.ldck"), Demo().vocabulary, o, {}, intrinsics); },
                                            {dir.file("compact.ldck"), "needs a FeatureSource"}));
  const FeatureSource shifted = [](FrameId f) { return Demo().features[f == 7 ? 8 : f]; };
  EXPECT_TRUE(test::ThrowsWith<FormatError>(
      [&] { LoopDetector::Load(dir.file("compact.ldck"), Demo().vocabulary, o, {}, intrinsics, shifted); },
      {"frame 7: the features given differ from the saved ones"}));
  const FeatureSource same = [](FrameId f) { return Demo().features[f]; };
  LoopDetector resumed = LoopDetector::Load(dir.file("compact.ldck"), Demo().vocabulary, o, {}, intrinsics, same);
  for (std::size_t i = half; i < n; ++i) ExpectSameDecision(resumed.Process(Demo().features[i], Time(i)), expected[i], i);
}

}  // namespace
}  // namespace loopdetect
