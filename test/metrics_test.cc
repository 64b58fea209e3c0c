#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "loopdetect/metrics.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::ThrowsWith;

// Ten frames; true loops (5,0), (6,1), (7,1), (9,2): loop frames 5, 6, 7, 9.
GroundTruth TenFrames() { return GroundTruth::FromPairs({{5, 0}, {6, 1}, {7, 1}, {9, 2}}, 10); }

TEST(Metrics, HandCountedDetections) {
  const std::vector<std::pair<int, int>> detections = {
      {5, 0},  // TP
      {6, 2},  // FP: frame 6 loops with 1, not 2
      {7, 1},  // TP
      {8, 3},  // FP: frame 8 has no loop
      {4, 4},  // ignored: a frame with itself is never eligible
  };
  const DetectionMetrics m = Evaluate(detections, 10, TenFrames());
  EXPECT_EQ(m.tp, 2);
  EXPECT_EQ(m.fp, 2);
  EXPECT_EQ(m.fn, 2);  // frames 6 and 9
  EXPECT_EQ(m.ignored, 1);
  EXPECT_EQ(m.frames, 10);
  EXPECT_EQ(m.gt_loop_frames, 4);
  EXPECT_DOUBLE_EQ(m.precision, 0.5);
  EXPECT_DOUBLE_EQ(m.recall, 0.5);
  EXPECT_DOUBLE_EQ(m.f1, 0.5);
}

TEST(Metrics, UnevenPrecisionAndRecall) {
  const DetectionMetrics m = Evaluate({{5, 0}, {6, 1}, {7, 1}, {8, 0}}, 10, TenFrames());
  EXPECT_EQ(m.tp, 3);
  EXPECT_EQ(m.fp, 1);
  EXPECT_EQ(m.fn, 1);
  EXPECT_DOUBLE_EQ(m.precision, 0.75);
  EXPECT_DOUBLE_EQ(m.recall, 0.75);
  const DetectionMetrics one = Evaluate({{9, 2}}, 10, TenFrames());
  EXPECT_DOUBLE_EQ(one.precision, 1.0);
  EXPECT_DOUBLE_EQ(one.recall, 0.25);
  EXPECT_DOUBLE_EQ(one.f1, 2 * 1.0 * 0.25 / 1.25);
}

TEST(Metrics, EmptyCasesAreDefined) {
  const DetectionMetrics none = Evaluate({}, 10, TenFrames());
  EXPECT_EQ(none.fn, 4);
  EXPECT_DOUBLE_EQ(none.precision, 1.0);  // no detection: precision defined as 1
  EXPECT_DOUBLE_EQ(none.recall, 0.0);
  EXPECT_DOUBLE_EQ(none.f1, 0.0);
  const GroundTruth no_loops = GroundTruth::FromPairs({}, 10);
  const DetectionMetrics quiet = Evaluate({}, 10, no_loops);
  EXPECT_DOUBLE_EQ(quiet.precision, 1.0);
  EXPECT_DOUBLE_EQ(quiet.recall, 1.0);  // nothing to find
  EXPECT_DOUBLE_EQ(quiet.f1, 1.0);
  const DetectionMetrics wrong = Evaluate({{3, 1}}, 10, no_loops);
  EXPECT_DOUBLE_EQ(wrong.precision, 0.0);
  EXPECT_DOUBLE_EQ(wrong.f1, 0.0);
}

TEST(Metrics, RepeatedQueryCountsItsFrameOnce) {
  const DetectionMetrics m = Evaluate({{5, 0}, {5, 0}, {0, 5}}, 10, TenFrames());
  EXPECT_EQ(m.tp, 3);
  EXPECT_EQ(m.fn, 3);
  EXPECT_DOUBLE_EQ(m.recall, 0.25);  // one loop frame of four found
}

TEST(Metrics, ShorterRunAndRangeErrors) {
  const DetectionMetrics m = Evaluate({{5, 0}}, 7, TenFrames());  // frames 0..6: loops at 5, 6
  EXPECT_EQ(m.gt_loop_frames, 2);
  EXPECT_EQ(m.fn, 1);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { Evaluate({{5, 0}, {8, 3}}, 7, TenFrames()); },
                                               {"detection 1 (8 -> 3) names frame 8, outside 0..6"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { Evaluate({}, 11, TenFrames()); },
                                               {"num_frames 11 is outside 0..10"}));
}

TEST(Metrics, PoseGroundTruthIgnoresIneligibleDetections) {
  // Out 30 m along x and back, 1 m and 1 s per frame, frames 0..60; frame 30 has no position.
  std::vector<Frame> frames;
  for (int k = 0; k <= 60; ++k) {
    Frame f;
    f.index = k;
    f.timestamp_s = k;
    f.has_position = k != 30;
    f.position = {static_cast<double>(k <= 30 ? k : 60 - k), 0.0, 0.0};
    frames.push_back(f);
  }
  const GroundTruth gt = GroundTruth::FromPositions(frames, GroundTruthOptions{});
  // Frame i > 30 is at x = 60 - i. Frame 30 has no position, so the path from frame 29 to 31 is
  // 0 m and the path from j <= 29 to i is i - j - 2 m. The best partner for the travel rule is
  // the earliest within 4 m, j = 56 - i: 2 i - 58 >= 25 m gives i >= 42.
  EXPECT_EQ(gt.num_loop_frames(), 19);  // 42..60
  EXPECT_TRUE(gt.HasTrueLoop(42));
  EXPECT_FALSE(gt.HasTrueLoop(41));
  const DetectionMetrics m = Evaluate({{50, 10},   // TP: same place, 40 m driven
                                       {50, 45},   // ignored: 5 s apart
                                       {31, 30},   // ignored: frame 30 has no position
                                       {55, 20},   // FP: eligible, 15 m apart
                                       {44, 17}},  // TP: 1 m apart, 25 m driven
                                      61, gt);
  EXPECT_EQ(m.tp, 2);
  EXPECT_EQ(m.fp, 1);
  EXPECT_EQ(m.ignored, 2);
  EXPECT_EQ(m.fn, 17);
  EXPECT_DOUBLE_EQ(m.precision, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.recall, 2.0 / 19.0);
}

// False loops by distance: frames on a line at hand-placed distances from frame 0. Frame 1 is
// 100 m away, 1 s after frame 0, so every later frame (20 s on) is eligible with frame 0 (gap
// >= 10 s, > 25 m driven); (1, 0) is only 1 s apart. Positions are exact in binary and
// sqrt(d * d) = d exactly, so the band edges are hit exactly.
std::vector<Frame> LineAtDistances(const std::vector<double>& distances_m) {
  std::vector<Frame> frames(2);
  frames[0].has_position = frames[1].has_position = true;
  frames[1].timestamp_s = 1.0;
  frames[1].position = {100.0, 0.0, 0.0};
  for (std::size_t k = 0; k < distances_m.size(); ++k) {
    Frame f;
    f.index = static_cast<int>(frames.size());
    f.timestamp_s = 20.0 + static_cast<double>(k);
    f.has_position = true;
    f.position = {0.0, distances_m[k], 0.0};
    frames.push_back(f);
  }
  frames[1].index = 1;
  return frames;
}

TEST(Metrics, FalseLoopsByDistanceBandWithTheBandEdgesIncludedInTheLowerBand) {
  // Frames 2..11 at these distances from frame 0.
  const std::vector<double> d = {4.0, 4.5, 5.99, 6.0, 6.01, 9.0, 10.0, 25.0, 25.01, 30.0};
  const std::vector<Frame> frames = LineAtDistances(d);
  const GroundTruth gt = GroundTruth::FromPositions(frames, GroundTruthOptions{});  // radius 4 m
  std::vector<std::pair<int, int>> detections = {{1, 0}};  // ignored: 1 s apart
  for (int k = 2; k < static_cast<int>(frames.size()); ++k) detections.emplace_back(k, 0);
  const DetectionMetrics m = Evaluate(detections, static_cast<int>(frames.size()), gt);
  EXPECT_EQ(m.ignored, 1);
  EXPECT_EQ(m.tp, 1);  // 4.0 m: within the radius, inclusive
  EXPECT_EQ(m.fp, 9);
  EXPECT_EQ(m.fp_bands.radius_to_6m, 3);    // 4.5, 5.99, 6.0
  EXPECT_EQ(m.fp_bands.from_6_to_10m, 3);   // 6.01, 9, 10
  EXPECT_EQ(m.fp_bands.from_10_to_25m, 1);  // 25
  EXPECT_EQ(m.fp_bands.beyond_25m, 2);      // 25.01, 30
  EXPECT_EQ(m.fp_bands.unknown, 0);
  // Either order of a pair is the same pair, the same distance.
  const DetectionMetrics swapped = Evaluate({{0, 5}, {0, 11}}, static_cast<int>(frames.size()), gt);
  EXPECT_EQ(swapped.fp_bands.radius_to_6m, 1);
  EXPECT_EQ(swapped.fp_bands.beyond_25m, 1);
}

TEST(Metrics, TheFirstBandStartsAtTheRadius) {
  // Radius 7 m: 6.5 m is a true loop, and nothing is left for the radius..6 m band.
  const std::vector<Frame> frames = LineAtDistances({6.5, 7.0, 7.5, 12.0});
  GroundTruthOptions options;
  options.radius_m = 7.0;
  const GroundTruth gt = GroundTruth::FromPositions(frames, options);
  const DetectionMetrics m = Evaluate({{2, 0}, {3, 0}, {4, 0}, {5, 0}}, static_cast<int>(frames.size()), gt);
  EXPECT_EQ(m.tp, 2);  // 6.5, 7.0
  EXPECT_EQ(m.fp, 2);
  EXPECT_EQ(m.fp_bands.radius_to_6m, 0);
  EXPECT_EQ(m.fp_bands.from_6_to_10m, 1);   // 7.5
  EXPECT_EQ(m.fp_bands.from_10_to_25m, 1);  // 12
}

TEST(Metrics, PairListFalseLoopsHaveNoDistance) {
  const DetectionMetrics m = Evaluate({{5, 0}, {6, 2}, {8, 3}}, 10, TenFrames());
  EXPECT_EQ(m.fp, 2);
  EXPECT_EQ(m.fp_bands.unknown, 2);
  EXPECT_EQ(m.fp_bands.radius_to_6m + m.fp_bands.from_6_to_10m + m.fp_bands.from_10_to_25m + m.fp_bands.beyond_25m, 0);
  // A pair list over frames that have positions holds no positions either.
  const std::vector<Frame> frames = LineAtDistances({30.0});
  const GroundTruth listed = GroundTruth::FromPairs({}, frames);
  EXPECT_FALSE(listed.Distance(2, 0).has_value());
  EXPECT_EQ(Evaluate({{2, 0}}, 3, listed).fp_bands.unknown, 1);
}

TEST(Metrics, GroundTruthDistanceOfAPair) {
  std::vector<Frame> frames = LineAtDistances({4.5, 30.0});
  frames[3].has_position = false;
  const GroundTruth gt = GroundTruth::FromPositions(frames, GroundTruthOptions{});
  ASSERT_TRUE(gt.Distance(2, 0).has_value());
  EXPECT_EQ(*gt.Distance(2, 0), 4.5);
  EXPECT_EQ(*gt.Distance(0, 2), 4.5);
  EXPECT_EQ(*gt.Distance(1, 0), 100.0);  // also for a pair that is not eligible
  EXPECT_EQ(*gt.Distance(2, 2), 0.0);
  EXPECT_FALSE(gt.Distance(3, 0).has_value());  // frame 3 has no position
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { gt.Distance(4, 0); }, {"first frame 4 is outside 0..3"}));
}

}  // namespace
}  // namespace loopdetect
