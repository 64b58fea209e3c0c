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

}  // namespace
}  // namespace loopdetect
