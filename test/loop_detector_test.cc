#include "loopdetect/loop_detector.h"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <gtest/gtest.h>

#include "loopdetect/config.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/detector/options_record.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/metrics.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "loopdetect/vocabulary_tree_index.h"
#include "test/demo_sequence.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::Demo;

LoopDetectorOptions DemoOptions() {
  LoopDetectorOptions o;
  return o;
}

std::vector<DetectionResult> RunDetector(LoopDetector* detector, std::size_t begin, std::size_t end) {
  std::vector<DetectionResult> out;
  for (std::size_t i = begin; i < end; ++i) out.push_back(detector->Process(Demo().features[i], Demo().dataset.frame(i).timestamp_s));
  return out;
}

void ExpectSameDecisions(const std::vector<DetectionResult>& a, const std::vector<DetectionResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].status, b[i].status) << i;
    EXPECT_EQ(a[i].match, b[i].match) << i;
    EXPECT_EQ(a[i].candidate, b[i].candidate) << i;
    EXPECT_EQ(a[i].score, b[i].score) << i;
    EXPECT_EQ(a[i].nss, b[i].nss) << i;
    EXPECT_EQ(a[i].verification.num_inliers, b[i].verification.num_inliers) << i;
    EXPECT_EQ(a[i].verification.inliers, b[i].verification.inliers) << i;
  }
}

// With the shipped demo configuration (config/sample.yaml: its detector and verification
// settings are chosen for frames ~10 m apart, see the comments there).
TEST(LoopDetector, FindsTheDemoLoopsWithoutFalsePositives) {
  const RunConfig config = LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml");
  LoopDetector detector(Demo().vocabulary, config.detector, {}, Demo().dataset.intrinsics());
  const auto results = RunDetector(&detector, 0, Demo().dataset.size());
  std::vector<std::pair<int, int>> detections;
  for (const DetectionResult& r : results)
    if (r.status == DetectionStatus::kLoop) detections.emplace_back(static_cast<int>(r.query), static_cast<int>(r.match));
  const GroundTruth gt = GroundTruth::FromPositions(Demo().dataset.frames(), GroundTruthOptions{});
  const DetectionMetrics m = Evaluate(detections, static_cast<int>(results.size()), gt);
  EXPECT_EQ(m.fp, 0);
  EXPECT_GE(m.recall, 0.3);  // 24 of 61 with the demo's settings (config/sample.yaml)
  EXPECT_EQ(detector.loops().size(), detections.size());
}

TEST(LoopDetector, EveryResultIsFullyFilled) {
  LoopDetector detector(Demo().vocabulary, DemoOptions(), {}, Demo().dataset.intrinsics());
  const auto results = RunDetector(&detector, 0, Demo().dataset.size());
  EXPECT_EQ(results.front().status, DetectionStatus::kCloseMatchesOnly);
  int loops = 0, with_pose = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const DetectionResult& r = results[i];
    EXPECT_EQ(r.query, i);
    EXPECT_EQ(r.num_features, static_cast<int>(Demo().features[i].size()));
    if (r.status == DetectionStatus::kLoop) {
      EXPECT_GE(r.match, 0);
      EXPECT_LT(r.match, static_cast<std::int64_t>(i));
      EXPECT_GE(r.verification.num_inliers, 12);
      EXPECT_EQ(static_cast<int>(r.verification.inliers.size()), r.verification.num_inliers);
      EXPECT_GE(r.nss, 0.3);
      EXPECT_LE(r.island_first, r.match);
      EXPECT_GE(r.island_last, r.match);
      EXPECT_GT(r.consistent_entries, 3);
      ++loops;
      if (r.verification.has_pose) {  // KITTI calib.txt gives intrinsics
        ++with_pose;
        EXPECT_NEAR(r.verification.translation.norm(), 1.0, 1e-9);
        EXPECT_LE(r.verification.pose_final_cost, r.verification.pose_initial_cost + 1e-9);
      }
    } else {
      EXPECT_EQ(r.match, -1);
    }
    if (r.status == DetectionStatus::kNoTemporalConsistency) {
      EXPECT_LE(r.consistent_entries, 3);
    }
    EXPECT_GE(r.times.total_ms, r.times.transform_ms);
  }
  EXPECT_GT(loops, 20);
  EXPECT_GE(with_pose, loops * 8 / 10);  // recoverable for nearly every verified loop
}

TEST(LoopDetector, LoadingACheckpointAndContinuingGivesTheUninterruptedResults) {
  const std::size_t n = Demo().dataset.size();
  LoopDetector uninterrupted(Demo().vocabulary, DemoOptions(), {}, Demo().dataset.intrinsics());
  const auto expected = RunDetector(&uninterrupted, 0, n);

  test::TempDir dir;
  LoopDetector first(Demo().vocabulary, DemoOptions(), {}, Demo().dataset.intrinsics());
  auto results = RunDetector(&first, 0, n / 2 + 7);
  first.Save(dir.file("state.ldck"));
  LoopDetector resumed = LoopDetector::Load(dir.file("state.ldck"), Demo().vocabulary, DemoOptions(), {}, Demo().dataset.intrinsics());
  EXPECT_EQ(resumed.num_frames(), n / 2 + 7);
  const auto rest = RunDetector(&resumed, n / 2 + 7, n);
  results.insert(results.end(), rest.begin(), rest.end());
  ExpectSameDecisions(results, expected);
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(resumed.result(static_cast<FrameId>(i)).status, expected[i].status);
}

// detector.confirm_window: a verified loop is reported only when the next frame verifies a match
// within the window of it; the decisions are exactly those of the undelayed run, filtered.
TEST(LoopDetector, ConfirmWindowKeepsOnlyLoopsConfirmedByTheNextFrame) {
  const std::size_t n = Demo().dataset.size();
  LoopDetector plain(Demo().vocabulary, DemoOptions(), {}, Demo().dataset.intrinsics());
  const auto raw = RunDetector(&plain, 0, n);
  LoopDetectorOptions o = DemoOptions();
  o.confirm_window = 3;
  LoopDetector delayed(Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
  const auto returned = RunDetector(&delayed, 0, n);
  int confirmed = 0, unconfirmed = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool verified = raw[i].status == DetectionStatus::kLoop;
    // What Process() returned: never a loop, pending where the plain run verified one.
    EXPECT_NE(returned[i].status, DetectionStatus::kLoop) << i;
    EXPECT_EQ(returned[i].status == DetectionStatus::kPendingConfirmation, verified) << i;
    EXPECT_EQ(returned[i].match, raw[i].match) << i;
    const DetectionStatus now = delayed.result(static_cast<FrameId>(i)).status;
    if (!verified) {
      EXPECT_EQ(now, raw[i].status) << i;
      continue;
    }
    if (i + 1 == n) {
      EXPECT_EQ(now, DetectionStatus::kPendingConfirmation);
      continue;
    }
    const bool next_near = raw[i + 1].status == DetectionStatus::kLoop && std::abs(raw[i + 1].match - raw[i].match) <= 3;
    EXPECT_EQ(now, next_near ? DetectionStatus::kLoop : DetectionStatus::kUnconfirmed) << i;
    EXPECT_EQ(returned[i + 1].confirmed_frame, next_near ? static_cast<std::int64_t>(i) : -1) << i;
    (next_near ? confirmed : unconfirmed)++;
  }
  EXPECT_GT(confirmed, 10);
  EXPECT_GT(unconfirmed, 0);
  EXPECT_EQ(delayed.loops().size(), static_cast<std::size_t>(confirmed));
  EXPECT_EQ(delayed.stats().loops, static_cast<std::size_t>(confirmed));

  // A checkpoint taken while a loop is pending resumes to the same decisions.
  std::size_t cut = 0;
  for (std::size_t i = n / 2; i + 1 < n && cut == 0; ++i)
    if (returned[i].status == DetectionStatus::kPendingConfirmation) cut = i + 1;
  ASSERT_GT(cut, 0u);
  test::TempDir dir;
  LoopDetector first(Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
  RunDetector(&first, 0, cut);
  first.Save(dir.file("state.ldck"));
  LoopDetector resumed = LoopDetector::Load(dir.file("state.ldck"), Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
  RunDetector(&resumed, cut, n);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(resumed.result(static_cast<FrameId>(i)).status, delayed.result(static_cast<FrameId>(i)).status) << i;
    EXPECT_EQ(resumed.result(static_cast<FrameId>(i)).confirmed_frame, returned[i].confirmed_frame) << i;
  }
  EXPECT_EQ(resumed.stats().loops, delayed.stats().loops);
}

TEST(LoopDetector, CheckpointOfAnotherVocabularyIsRefused) {
  test::TempDir dir;
  LoopDetector detector(Demo().vocabulary, DemoOptions());
  RunDetector(&detector, 0, 20);
  detector.Save(dir.file("state.ldck"));
  VocabularyTrainOptions vo;
  vo.branching = 4;
  vo.levels = 3;
  auto other = std::make_shared<Vocabulary>(Vocabulary::Train({Demo().features[0].descriptors}, vo));
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(dir.file("state.ldck"), other, DemoOptions()); },
                                            {dir.file("state.ldck") + ": made by another index (saved: 'vocabulary_tree vocabulary="}));
}

// A checkpoint is trusted input for the next detections and for the tool's outputs (which index
// frame lists with a result's match): a sealed file whose state processing could never reach is
// refused. Offsets below follow the layout of checkpoint.cc for one frame without features.
TEST(LoopDetector, CheckpointsWithImpossibleStatesAreRefused) {
  test::TempDir dir;
  auto vocabulary = std::make_shared<const Vocabulary>(internal::MakeSyntheticVocabulary(3, 3, 7));
  LoopDetectorOptions options;
  options.direct_index_levels_up = 1;
  LoopDetector detector(vocabulary, options);
  detector.Process(Features{}, 0.0);
  detector.Save(dir.file("good.ldck"));
  const std::string good = test::ReadText(dir.file("good.ldck"));
  auto patched = [&](std::size_t offset, const void* bytes, std::size_t size) {
    std::string s = good;
    std::memcpy(s.data() + offset, bytes, size);
    const std::uint64_t checksum = internal::Hash64(s.data(), s.size() - 8);
    std::memcpy(s.data() + s.size() - 8, &checksum, 8);
    test::WriteText(dir.file("bad.ldck"), s);
    return dir.file("bad.ldck");
  };
  // header 12 + the option record r (count 8, then each key and value as 8 + length) + index
  // description (8 + its length) + database 60 + frame count 8 + frame 48 (time, keyframe id,
  // size, keypoints, descriptor kind and width, descriptors) + its odometry 57 (flag, quaternion, centre) + previous bag 16
  // = 201 + d + r: the window.
  std::size_t r = 8;
  for (const auto& [key, value] : internal::RecordOptions(options, {}, std::nullopt)) r += 16 + key.size() + value.size();
  const std::size_t d = 8 + VocabularyTreeIndex(vocabulary, 1).Description().size() + r + 1;  // + the features flag
  const std::int32_t huge = 0x7fffffff;
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(patched(201 + d, &huge, 4), vocabulary, options); },
                                            {"invalid temporal window state"}));
  // An odometry quaternion that is not a rotation (the frame's odometry starts at 12+60+8+48 = 128 + d).
  const double two = 2.0;
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(patched(129 + d, &two, 8), vocabulary, options); },
                                            {"frame 0: invalid odometry pose"}));
  // + window 16 + result count 8 = 225 + d: the first result (status 4, query 4, query id 8,
  // time 8, match 8, match id 8).
  const std::int32_t loop = 0;
  const std::int64_t match = 5;
  std::string s = good;
  std::memcpy(s.data() + 225 + d, &loop, 4);
  std::memcpy(s.data() + 249 + d, &match, 8);
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(patched(0, s.data(), 265 + d), vocabulary, options); },
                                            {"result of frame 0: frame numbers out of range"}));
  EXPECT_EQ(LoopDetector::Load(patched(0, good.data(), 8), vocabulary, options).num_frames(), 1u);  // the layout is right
}

TEST(LoopDetector, ResultsCanBeReadFromAnotherThreadWhileFramesAreAdded) {
  LoopDetector detector(Demo().vocabulary, DemoOptions(), {}, Demo().dataset.intrinsics());
  std::atomic<bool> done{false};
  std::atomic<int> inconsistencies{0};
  std::thread reader([&] {
    std::size_t last = 0;
    while (!done) {
      const std::size_t n = detector.num_frames();
      if (n < last) ++inconsistencies;
      last = n;
      if (n > 0 && detector.result(static_cast<FrameId>(n - 1)).query != n - 1) ++inconsistencies;
      for (const DetectionResult& r : detector.loops())
        if (r.status != DetectionStatus::kLoop || r.match < 0) ++inconsistencies;
      const DetectorStats s = detector.stats();
      if (s.loops > s.frames) ++inconsistencies;
    }
  });
  RunDetector(&detector, 0, 200);
  done = true;
  reader.join();
  EXPECT_EQ(inconsistencies.load(), 0);
  EXPECT_EQ(detector.num_frames(), 200u);
}

TEST(LoopDetector, DecreasingTimestampsAndInconsistentFeaturesAreRejected) {
  LoopDetector detector(Demo().vocabulary, DemoOptions());
  detector.Process(Demo().features[0], 1.0);
  EXPECT_THROW(detector.Process(Demo().features[1], 0.5), InvalidArgumentError);
  Features broken = Demo().features[1];
  broken.keypoints.pop_back();
  EXPECT_THROW(detector.Process(broken, 2.0), InvalidArgumentError);
  EXPECT_EQ(detector.num_frames(), 1u);
  EXPECT_THROW(detector.result(5), std::out_of_range);
}

// A blank image has no keypoints: the frame is processed (it keeps its number in the sequence),
// says no_features, and frames after it are detected as usual; a checkpoint keeps the status.
TEST(LoopDetector, FramesWithoutFeaturesAreProcessedNotRejected) {
  test::TempDir dir;
  LoopDetector detector(Demo().vocabulary, DemoOptions());
  for (int i = 0; i < 40; ++i) {
    const DetectionResult r = detector.Process(Features{}, 0.1 * i);
    EXPECT_EQ(r.status, DetectionStatus::kNoFeatures) << i;
    EXPECT_EQ(r.num_features, 0);
    EXPECT_EQ(r.match, -1);
  }
  EXPECT_STREQ(ToString(DetectionStatus::kNoFeatures), "no_features");
  const DetectionResult next = detector.Process(Demo().features[0], 5.0);
  EXPECT_NE(next.status, DetectionStatus::kNoFeatures);
  EXPECT_GT(next.num_features, 0);
  detector.Save(dir.file("blank.ldck"));
  const LoopDetector loaded = LoopDetector::Load(dir.file("blank.ldck"), Demo().vocabulary, DemoOptions());
  ASSERT_EQ(loaded.num_frames(), 41u);
  EXPECT_EQ(loaded.result(39).status, DetectionStatus::kNoFeatures);
  EXPECT_EQ(loaded.result(40).status, next.status);
}

TEST(LoopDetector, DislocalInFramesExcludesRecentFrames) {
  LoopDetectorOptions o = DemoOptions();
  o.dislocal_frames = 5;
  LoopDetector detector(Demo().vocabulary, o);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(detector.Process(Demo().features[0], i).status, DetectionStatus::kCloseMatchesOnly);
  EXPECT_NE(detector.Process(Demo().features[0], 6).status, DetectionStatus::kCloseMatchesOnly);
}

TEST(LoopDetectorOptions, InvalidValuesAreAllListed) {
  LoopDetectorOptions o;
  o.alpha = -1;
  o.k = -2;
  o.verify_candidates = 0;
  try {
    o.Check();
    FAIL();
  } catch (const InvalidArgumentError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("alpha"), std::string::npos);
    EXPECT_NE(what.find("k must"), std::string::npos);
    EXPECT_NE(what.find("verify_candidates"), std::string::npos);
  }
}

}  // namespace
}  // namespace loopdetect

namespace loopdetect {
namespace {

TEST(LoopDetector, ShippedDemoVocabularyIsTheOneTrainedOnEveryThirdDemoFrame) {
  // data/kitti_demo/vocabulary.ldv must stay what config/sample.yaml's comment says it is.
  const Vocabulary shipped = Vocabulary::Load(std::string(LOOPDETECT_SOURCE_DIR) + "/data/kitti_demo/vocabulary.ldv");
  EXPECT_TRUE(shipped == *Demo().vocabulary);
}

TEST(ReplayCache, SharedAcrossSettingsGivesExactlyTheUncachedDecisions) {
  const auto cache = MakeReplayCache();
  for (double alpha : {0.2, 0.4, 0.2}) {
    LoopDetectorOptions o = DemoOptions();
    o.alpha = alpha;
    o.verify_candidates = 5;
    LoopDetector plain(Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
    LoopDetector cached(Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
    cached.UseReplayCache(cache);
    ExpectSameDecisions(RunDetector(&cached, 0, Demo().dataset.size()), RunDetector(&plain, 0, Demo().dataset.size()));
  }
  EXPECT_GT(GetReplayCacheStats(*cache).reused, 0u);
}

// The pose walk's steps with fewer pose starts are cached under their own options: a setting
// must never get a walk step's cheaper pose where it asked for the full one, or the reverse.
TEST(ReplayCache, PoseWalkSettingsWithOtherStepPosesGiveTheUncachedDecisionsAndPoses) {
  const auto cache = MakeReplayCache();
  std::size_t walked = 0;
  for (int starts : {0, -1, 0, 2}) {
    LoopDetectorOptions o = DemoOptions();
    o.verify_candidates = 5;
    o.pose_walk_steps = 30;
    o.pose_walk_reject = false;  // keep walking loops on this sparse sequence
    o.pose_walk_cos = 0.3;       // walk from most matches (frames ~10 m apart)
    o.pose_walk_essential_ransacs = starts;
    LoopDetector plain(Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
    LoopDetector cached(Demo().vocabulary, o, {}, Demo().dataset.intrinsics());
    cached.UseReplayCache(cache);
    const auto a = RunDetector(&cached, 0, Demo().dataset.size());
    const auto b = RunDetector(&plain, 0, Demo().dataset.size());
    ExpectSameDecisions(a, b);
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].verification.has_pose, b[i].verification.has_pose) << i;
      EXPECT_TRUE(a[i].verification.rotation == b[i].verification.rotation) << i;
      EXPECT_TRUE(a[i].verification.translation == b[i].verification.translation) << i;
      EXPECT_EQ(a[i].candidates_verified, b[i].candidates_verified) << i;
      if (a[i].candidates_verified > o.verify_candidates) ++walked;  // at least one walk step
    }
  }
  EXPECT_GT(walked, 0u) << "no setting walked: the test does not exercise the walk's cache entries";
}

TEST(ReplayCache, RefusesAFrameThatDiffersFromTheCachedOne) {
  const auto cache = MakeReplayCache();
  LoopDetector first(Demo().vocabulary, DemoOptions());
  first.UseReplayCache(cache);
  first.Process(Demo().features[0], 0.0);
  LoopDetector second(Demo().vocabulary, DemoOptions());
  second.UseReplayCache(cache);
  EXPECT_THROW(second.Process(Demo().features[1], 0.0), InvalidArgumentError);
}

}  // namespace
}  // namespace loopdetect
