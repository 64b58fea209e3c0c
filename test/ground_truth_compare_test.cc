// The pose-derived ground truth against a published pair list, on trajectories small enough to
// work out by hand, and `loopdetect gt compare` as a user runs it.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "loopdetect/ground_truth_compare.h"
#include "loopdetect/trajectory_frames.h"
#include "test/cli_util.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

// Ten frames one second apart, 2 m steps round a 4 m square and back along its first side,
// shifted 0.5 m: (0,0) (2,0) (4,0) (4,2) (4,4) (2,4) (0,4) (0,2) (0,0.5) (2,0.5).
// Path length from frame 0: 0 2 4 6 8 10 12 14 15.5 17.5 m.
const double kSquare[10][2] = {{0, 0}, {2, 0}, {4, 0}, {4, 2}, {4, 4}, {2, 4}, {0, 4}, {0, 2}, {0, 0.5}, {2, 0.5}};

std::string SquarePoses() {
  std::string text;
  for (const auto& p : kSquare) {
    text += "1 0 0 " + std::to_string(p[0]) + " 0 1 0 " + std::to_string(p[1]) + " 0 0 1 0\n";
  }
  return text;
}

std::string SquareTimes() {
  std::string text;
  for (int k = 0; k < 10; ++k) text += std::to_string(k) + ".0\n";
  return text;
}

// Published list for the square, one pair per class (see CountsEachPublishedPairOnce):
// (8,0) 0.5 m, (9,1) 0.5 m given in the other order, (9,0) 2.06 m, (7,0) 2 m: eligible;
// (3,2) 1 s apart; (3,0) 3 s apart but only 6 m of path; plus a duplicate and an (i, i) entry.
const char* kSquarePairs = "# row col\n8 0\n1 9\n9 0\n7 0\n3 2\n3 0\n8 0\n5 5\n";

// Rule for the square: radius 1 m, 3 s, 7 m.
GroundTruthCompareOptions SquareRule() {
  GroundTruthCompareOptions options;
  options.ground_truth.radius_m = 1.0;
  options.ground_truth.min_gap_s = 3.0;
  options.ground_truth.min_travel_m = 7.0;
  options.histogram_bin_m = 1.0;
  options.histogram_max_m = 5.0;
  return options;
}

struct SquareFiles {
  TempDir dir;
  std::string poses = dir.file("poses.txt");
  std::string times = dir.file("times.txt");
  std::string pairs = dir.file("pairs.txt");
  SquareFiles() {
    WriteText(poses, SquarePoses());
    WriteText(times, SquareTimes());
    WriteText(pairs, kSquarePairs);
  }
};

TEST(GroundTruthCompare, CountsEachPublishedPairOnceInTheClassOurRuleGivesIt) {
  const SquareFiles files;
  const GroundTruthComparison c = CompareGroundTruth(ReadKittiTrajectoryFrames(files.poses, files.times),
                                                     LoadGroundTruthPairs(files.pairs), SquareRule());
  EXPECT_EQ(c.frames, 10);
  EXPECT_EQ(c.positioned_frames, 10);
  // Within 1 m and eligible: (8,0) and (9,1) only.
  EXPECT_EQ(c.pose_pairs, 2);
  EXPECT_EQ(c.pose_loop_frames, 2);
  EXPECT_EQ(c.published_pairs, 6);          // duplicate and (5,5) dropped
  EXPECT_EQ(c.published_query_frames, 4);   // 3, 7, 8, 9
  EXPECT_EQ(c.published_frames, 7);         // 0, 1, 2, 3, 7, 8, 9
  EXPECT_EQ(c.published_true_loops, 2);     // (8,0), (9,1)
  EXPECT_EQ(c.published_eligible_far, 2);   // (9,0), (7,0)
  EXPECT_EQ(c.published_too_close_in_time, 1);  // (3,2)
  EXPECT_EQ(c.published_too_little_travel, 1);  // (3,0)
  EXPECT_EQ(c.published_without_position, 0);
  EXPECT_EQ(c.published_not_eligible(), 2);
  EXPECT_DOUBLE_EQ(c.published_min_gap_s, 1.0);     // (3,2)
  EXPECT_DOUBLE_EQ(c.published_min_travel_m, 2.0);  // (3,2)
  EXPECT_EQ(c.common_frames, 2);                    // 8, 9
  EXPECT_EQ(c.pose_loop_frames_not_published, 0);
  EXPECT_EQ(c.published_query_frames_not_pose_loops, 2);  // 3, 7
  EXPECT_TRUE(c.sweep.empty());
  EXPECT_EQ(c.best_pair_f1, -1);
}

TEST(GroundTruthCompare, SummarisesThePublishedDistancesWithInterpolatedPercentiles) {
  const SquareFiles files;
  const DistanceSummary d = CompareGroundTruth(ReadKittiTrajectoryFrames(files.poses, files.times),
                                               LoadGroundTruthPairs(files.pairs), SquareRule())
                                .published_distances;
  // Sorted: 0.5 0.5 2 2 sqrt(4.25) sqrt(20).
  const double a = std::sqrt(4.25), b = std::sqrt(20.0);
  EXPECT_EQ(d.count, 6);
  EXPECT_DOUBLE_EQ(d.min_m, 0.5);
  EXPECT_DOUBLE_EQ(d.median_m, 2.0);           // rank 2.5, between 2 and 2
  EXPECT_NEAR(d.p90_m, a + 0.5 * (b - a), 1e-12);   // rank 4.5
  EXPECT_NEAR(d.p95_m, a + 0.75 * (b - a), 1e-12);  // rank 4.75
  EXPECT_DOUBLE_EQ(d.max_m, b);
  EXPECT_EQ(d.histogram, (std::vector<std::int64_t>{2, 0, 3, 0, 1}));  // 1 m bins up to 5 m
  EXPECT_EQ(d.beyond, 0);
}

TEST(GroundTruthCompare, SweepMeasuresAgreementAtEachRadiusAndPicksTheBest) {
  const SquareFiles files;
  GroundTruthCompareOptions options = SquareRule();
  options.sweep_radii_m = {0.4, 1.0, 2.1};
  const GroundTruthComparison c =
      CompareGroundTruth(ReadKittiTrajectoryFrames(files.poses, files.times), LoadGroundTruthPairs(files.pairs), options);
  ASSERT_EQ(c.sweep.size(), 3u);
  // 0.4 m: nothing is that close.
  EXPECT_EQ(c.sweep[0].pose_pairs, 0);
  EXPECT_EQ(c.sweep[0].common_pairs, 0);
  EXPECT_DOUBLE_EQ(c.sweep[0].pair_f1, 0.0);
  // 1 m: the two 0.5 m pairs, both published; F1 = 2*2/(2+6), frames 2*2/(2+4).
  EXPECT_EQ(c.sweep[1].pose_pairs, 2);
  EXPECT_EQ(c.sweep[1].common_pairs, 2);
  EXPECT_DOUBLE_EQ(c.sweep[1].pair_f1, 0.5);
  EXPECT_DOUBLE_EQ(c.sweep[1].frame_f1, 4.0 / 6.0);
  // 2.1 m: (7,0) (8,0) (8,1) (9,0) (9,1) (9,2); four published; frames 7, 8, 9 all published.
  EXPECT_EQ(c.sweep[2].pose_pairs, 6);
  EXPECT_EQ(c.sweep[2].pose_loop_frames, 3);
  EXPECT_EQ(c.sweep[2].common_pairs, 4);
  EXPECT_EQ(c.sweep[2].common_frames, 3);
  EXPECT_DOUBLE_EQ(c.sweep[2].pair_f1, 8.0 / 12.0);
  EXPECT_DOUBLE_EQ(c.sweep[2].frame_f1, 6.0 / 7.0);
  EXPECT_EQ(c.best_pair_f1, 2);
  EXPECT_EQ(c.best_frame_f1, 2);
  // The main counts stay those of the rule's own radius.
  EXPECT_EQ(c.pose_pairs, 2);
}

TEST(GroundTruthCompare, PairsWithAnUnpositionedFrameAreNotEligibleAndHaveNoDistance) {
  std::vector<Frame> frames(4);
  const double t[4] = {0, 5, 10, 20};
  for (int k = 0; k < 4; ++k) {
    frames[static_cast<std::size_t>(k)].index = k;
    frames[static_cast<std::size_t>(k)].timestamp_s = t[k];
    frames[static_cast<std::size_t>(k)].has_position = k != 1;
  }
  frames[2].position = {10, 0, 0};
  frames[3].position = {0, 0.2, 0};
  GroundTruthCompareOptions options;
  options.ground_truth.radius_m = 1.0;
  options.ground_truth.min_gap_s = 1.0;
  options.ground_truth.min_travel_m = 0.0;
  const GroundTruthComparison c = CompareGroundTruth(frames, {{1, 0}, {3, 1}, {3, 0}}, options);
  EXPECT_EQ(c.positioned_frames, 3);
  EXPECT_EQ(c.published_without_position, 2);
  EXPECT_EQ(c.published_true_loops, 1);  // (3,0): 0.2 m
  EXPECT_EQ(c.published_distances.count, 1);
  EXPECT_DOUBLE_EQ(c.published_distances.max_m, 0.2);
  EXPECT_NEAR(c.published_min_travel_m, 10.0 + std::hypot(10.0, 0.2), 1e-12);  // 0 -> 2 -> 3
}

TEST(GroundTruthCompare, DistancesAtOrBeyondTheLastBinEdgeAreCountedApart) {
  const DistanceSummary d = SummarizeDistances({0.0, 0.99, 1.0, 3.5, 4.0, 9.0}, 2.0, 4.0);
  EXPECT_EQ(d.histogram, (std::vector<std::int64_t>{3, 1}));
  EXPECT_EQ(d.beyond, 2);
  EXPECT_DOUBLE_EQ(d.median_m, (1.0 + 3.5) / 2.0);
  const DistanceSummary empty = SummarizeDistances({}, 1.0, 20.0);
  EXPECT_EQ(empty.count, 0);
  EXPECT_EQ(empty.histogram.size(), 20u);
  EXPECT_DOUBLE_EQ(empty.max_m, 0.0);
}

TEST(GroundTruthCompare, RefusesPairsOutsideTheFramesAndBadOptions) {
  const SquareFiles files;
  const std::vector<Frame> frames = ReadKittiTrajectoryFrames(files.poses, files.times);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { CompareGroundTruth(frames, {{10, 0}}, SquareRule()); },
                                               {"names frame 10", "outside 0..9"}));
  GroundTruthCompareOptions bad = SquareRule();
  bad.histogram_bin_m = 0.0;
  bad.sweep_radii_m = {-1.0};
  bad.ground_truth.radius_m = 0.0;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { CompareGroundTruth(frames, {}, bad); },
                                               {"histogram_bin_m", "sweep_radii_m[0]", "radius_m"}));
}

TEST(TrajectoryFrames, KittiFramesTakeTheTimesFileOrFixedSteps) {
  const SquareFiles files;
  const std::vector<Frame> timed = ReadKittiTrajectoryFrames(files.poses, files.times);
  ASSERT_EQ(timed.size(), 10u);
  EXPECT_EQ(timed[9].index, 9);
  EXPECT_DOUBLE_EQ(timed[9].timestamp_s, 9.0);
  EXPECT_DOUBLE_EQ(timed[9].position.y(), 0.5);
  const std::vector<Frame> stepped = ReadKittiTrajectoryFrames(files.poses, "", 0.25);
  EXPECT_DOUBLE_EQ(stepped[9].timestamp_s, 2.25);
  WriteText(files.dir.file("short_times.txt"), "0\n1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadKittiTrajectoryFrames(files.poses, files.dir.file("short_times.txt")); },
                                      {files.dir.file("short_times.txt"), "2 times", "10 poses"}));
}

TEST(TrajectoryFrames, NewCollegeRowsBecomeFramesInImageOrderWithNaNAsNoPosition) {
  TempDir dir;
  WriteText(dir.file("coords.txt"), "0001.jpg 1.5 -2.0\n0002.jpg NaN NaN\n0003.jpg 3 4 \n");
  const std::vector<Frame> frames = ReadNewCollegeCoordinateFrames(dir.file("coords.txt"));
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_TRUE(frames[0].has_position);
  EXPECT_DOUBLE_EQ(frames[0].position.y(), -2.0);
  EXPECT_FALSE(frames[1].has_position);
  EXPECT_EQ(frames[2].index, 2);
  EXPECT_EQ(frames[2].image_path, "0003.jpg");
  EXPECT_DOUBLE_EQ(frames[2].timestamp_s, 0.2);
  WriteText(dir.file("gap.txt"), "0001.jpg 1 2\n0003.jpg 3 4\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadNewCollegeCoordinateFrames(dir.file("gap.txt")); },
                                      {dir.file("gap.txt") + ":2:", "expected 0002.jpg"}));
}

TEST(GtCompareCli, ReportsTheCountsAndWritesTheJson) {
  const SquareFiles files;
  const test::CliOutcome o = test::RunCli("gt compare --poses " + files.poses + " --times " + files.times +
                                          " --radius 1 --min-gap-s 3 --min-travel-m 7 --sweep-step 0 --pairs " +
                                          files.pairs + " --out " + files.dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("pose-derived: 2 true-loop pairs, 2 loop frames"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("published: 6 pairs, 4 query frames"), std::string::npos) << o.output;
  const std::string json = test::ReadText(files.dir.file("out/gt_compare.json"));
  for (const char* key : {"\"published_true_loops\": 2,", "\"published_eligible_far\": 2,", "\"published_too_close_in_time\": 1,",
                          "\"published_too_little_travel\": 1,", "\"histogram\": [", "\"best_pair_f1_radius_m\": null"}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
  }
}

TEST(GtCompareCli, MissingFilesExitWithOneAndNameTheFile) {
  const SquareFiles files;
  test::CliOutcome o = test::RunCli("gt compare --poses " + files.dir.file("nope.txt") + " --radius 4 --pairs " + files.pairs);
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find(files.dir.file("nope.txt")), std::string::npos) << o.output;
  o = test::RunCli("gt compare --poses " + files.poses + " --radius 4 --pairs " + files.dir.file("no_pairs.txt"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find(files.dir.file("no_pairs.txt")), std::string::npos) << o.output;
  WriteText(files.dir.file("long.txt"), "10 2\n");
  o = test::RunCli("gt compare --poses " + files.poses + " --radius 4 --pairs " + files.dir.file("long.txt"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find(files.dir.file("long.txt") + ": pair (10, 2) names frame 10"), std::string::npos) << o.output;
}

TEST(GtCompareCli, MissingOrConflictingArgumentsExitWithTwo) {
  const SquareFiles files;
  test::CliOutcome o = test::RunCli("gt compare --poses " + files.poses + " --radius 4");
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_NE(o.output.find("--pairs is required"), std::string::npos) << o.output;
  o = test::RunCli("gt compare --pairs " + files.pairs + " --radius 4");  // neither positions file
  EXPECT_EQ(o.exit_code, 2) << o.output;
  o = test::RunCli("gt compare --poses " + files.poses + " --pairs " + files.pairs + " --radius -1");
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_NE(o.output.find("radius_m"), std::string::npos) << o.output;
}

}  // namespace
}  // namespace loopdetect
