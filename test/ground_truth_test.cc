#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::FixturePath;
using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

Frame At(double t, double x, double y, double z = 0.0) {
  Frame f;
  f.timestamp_s = t;
  f.has_position = true;
  f.position = {x, y, z};
  return f;
}

Frame Unknown(double t) {
  Frame f;
  f.timestamp_s = t;
  return f;
}

std::vector<Frame> Indexed(std::vector<Frame> frames) {
  for (std::size_t k = 0; k < frames.size(); ++k) frames[k].index = static_cast<int>(k);
  return frames;
}

// A 20 m square driven twice at 1 m/s, one frame per metre and second:
// (0,0) -> (20,0) -> (20,20) -> (0,20) -> (0,0), frames 0..159, frame 80 back at the start.
std::vector<Frame> SquareTwice() {
  std::vector<Frame> frames;
  for (int k = 0; k < 160; ++k) {
    const int s = k % 80;
    double x = 0, y = 0;
    if (s < 20) {
      x = s;
    } else if (s < 40) {
      x = 20;
      y = s - 20;
    } else if (s < 60) {
      x = 60 - s;
      y = 20;
    } else {
      y = 80 - s;
    }
    frames.push_back(At(k, x, y));
  }
  return Indexed(frames);
}

// The contract, computed the slow way.
bool BruteForceTrueLoop(const std::vector<Frame>& f, int i, int j, const GroundTruthOptions& o) {
  if (j >= i || !f[i].has_position || !f[j].has_position) return false;
  double travelled = 0.0;
  int last = j;
  for (int k = j + 1; k <= i; ++k) {
    if (!f[k].has_position) continue;
    travelled += (f[k].position - f[last].position).norm();
    last = k;
  }
  return f[i].timestamp_s - f[j].timestamp_s >= o.min_gap_s && travelled >= o.min_travel_m - 1e-9 &&
         (f[i].position - f[j].position).norm() <= o.radius_m;
}

TEST(GroundTruth, SquareDrivenTwice) {
  const std::vector<Frame> frames = SquareTwice();
  const GroundTruth gt = GroundTruth::FromPositions(frames, GroundTruthOptions{});
  EXPECT_EQ(gt.num_frames(), 160);
  // Lap 1: frames 76..79 ((0,4)..(0,1)) are within 4 m of frame 0 after 76+ m; frame 75 at (0,5)
  // is 5 m from everything early. Lap 2: every frame i is on frame i - 80.
  for (int i = 0; i < 76; ++i) EXPECT_FALSE(gt.HasTrueLoop(i)) << i;
  for (int i = 76; i < 160; ++i) EXPECT_TRUE(gt.HasTrueLoop(i)) << i;
  EXPECT_EQ(gt.num_loop_frames(), 84);
  EXPECT_TRUE(gt.IsTrueLoop(120, 40));
  EXPECT_TRUE(gt.IsTrueLoop(40, 120));  // unordered
  EXPECT_TRUE(gt.IsTrueLoop(78, 1));    // sqrt(5) m apart, 77 m driven
  EXPECT_FALSE(gt.IsTrueLoop(120, 100));  // 20 s and 20 m apart: eligible, too far
  EXPECT_TRUE(gt.IsEligible(120, 100) == false);  // 20 m driven < 25 m
  EXPECT_TRUE(gt.IsEligible(130, 100));
  EXPECT_FALSE(gt.IsEligible(5, 5));
  // Frame 80 at (0,0): frames 0..4 qualify; 76..79 are as close but driven < 25 m ago.
  EXPECT_EQ(gt.TrueLoopsOf(80), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(gt.TrueLoopsOf(10).empty());
}

TEST(GroundTruth, StoppedCameraIsNoLoop) {
  std::vector<Frame> frames;
  for (int k = 0; k < 30; ++k) frames.push_back(At(3.4 * k, 5.0, 5.0));  // 99 s standing still
  GroundTruthOptions options;
  const GroundTruth gt = GroundTruth::FromPositions(Indexed(frames), options);
  EXPECT_EQ(gt.num_loop_frames(), 0);
  EXPECT_FALSE(gt.IsEligible(29, 0));  // 98.6 s apart, 0 m driven
  options.min_travel_m = 0.0;
  const GroundTruth no_travel_rule = GroundTruth::FromPositions(Indexed(frames), options);
  EXPECT_EQ(no_travel_rule.num_loop_frames(), 27);  // frames 3..29 are >= 10 s after frame 0
  EXPECT_FALSE(no_travel_rule.HasTrueLoop(2));     // 6.8 s
}

TEST(GroundTruth, TimeGapBoundary) {
  // Out 30 m and back: the travel rule holds; only the time decides.
  const std::vector<Frame> exactly = Indexed({At(0.0, 0, 0), At(5.0, 30, 0), At(10.0, 0, 0)});
  EXPECT_TRUE(GroundTruth::FromPositions(exactly, {}).IsTrueLoop(2, 0));  // gap = 10 s exactly
  const std::vector<Frame> under = Indexed({At(0.0, 0, 0), At(5.0, 30, 0), At(9.999, 0, 0)});
  const GroundTruth gt = GroundTruth::FromPositions(under, {});
  EXPECT_FALSE(gt.IsEligible(2, 0));
  EXPECT_FALSE(gt.HasTrueLoop(2));
}

TEST(GroundTruth, TravelBoundary) {
  const std::vector<Frame> exactly = Indexed({At(0, 0, 0), At(10, 12.5, 0), At(20, 0, 0)});  // 25 m
  EXPECT_TRUE(GroundTruth::FromPositions(exactly, {}).HasTrueLoop(2));
  const std::vector<Frame> under = Indexed({At(0, 0, 0), At(10, 12.4, 0), At(20, 0, 0)});  // 24.8 m
  EXPECT_FALSE(GroundTruth::FromPositions(under, {}).HasTrueLoop(2));
}

TEST(GroundTruth, RadiusBoundary) {
  const std::vector<Frame> at_radius = Indexed({At(0, 0, 0), At(10, 30, 0), At(20, 4.0, 0)});
  EXPECT_TRUE(GroundTruth::FromPositions(at_radius, {}).IsTrueLoop(2, 0));
  const std::vector<Frame> beyond = Indexed({At(0, 0, 0), At(10, 30, 0), At(20, 4.001, 0)});
  const GroundTruth gt = GroundTruth::FromPositions(beyond, {});
  EXPECT_TRUE(gt.IsEligible(2, 0));
  EXPECT_FALSE(gt.IsTrueLoop(2, 0));
  // Three dimensions count: 3 m up and 3 m across is 4.24 m.
  const std::vector<Frame> diagonal = Indexed({At(0, 0, 0, 0), At(10, 30, 0), At(20, 3, 0, 3)});
  EXPECT_FALSE(GroundTruth::FromPositions(diagonal, {}).HasTrueLoop(2));
}

TEST(GroundTruth, FramesWithoutPositionNeverLoop) {
  // Out and back with GPS lost on the way and at one revisit.
  const std::vector<Frame> frames =
      Indexed({At(0, 0, 0), Unknown(5), At(10, 20, 0), Unknown(15), At(20, 0, 0), Unknown(30)});
  const GroundTruth gt = GroundTruth::FromPositions(frames, {});
  EXPECT_TRUE(gt.IsTrueLoop(4, 0));  // 40 m driven, counted over frames with a position
  EXPECT_FALSE(gt.IsEligible(5, 0));
  EXPECT_FALSE(gt.IsEligible(3, 0));
  EXPECT_FALSE(gt.HasTrueLoop(5));
  EXPECT_TRUE(gt.TrueLoopsOf(5).empty());
  EXPECT_EQ(gt.num_loop_frames(), 1);
}

TEST(GroundTruth, BadInputsAreRejected) {
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>(
      [] { GroundTruth::FromPositions(Indexed({At(1, 0, 0), At(0.5, 1, 0)}), {}); },
      {"frame 1", "0.5 s is earlier than frame 0"}));
  Frame nan_position = At(1, 0, 0);
  nan_position.position.x() = std::nan("");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { GroundTruth::FromPositions(Indexed({At(0, 0, 0), nan_position}), {}); },
                                               {"frame 1", "non-finite position"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { GroundTruth::FromPositions(Indexed({Unknown(std::nan(""))}), {}); },
                                               {"frame 0", "has time nan"}));
  GroundTruthOptions options;
  options.radius_m = 0.0;
  options.min_gap_s = -1.0;
  options.min_travel_m = std::nan("");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { options.Check(); },
                                               {"radius_m must be > 0", "min_gap_s must be >= 0", "min_travel_m must be >= 0"}));
  const GroundTruth gt = GroundTruth::FromPositions(SquareTwice(), {});
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { gt.HasTrueLoop(160); }, {"query frame 160 is outside 0..159"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { gt.IsTrueLoop(3, -1); }, {"second frame -1 is outside 0..159"}));
}

TEST(GroundTruth, GridAgreesWithBruteForceOnALongNoisyRun) {
  // 20000 frames going round a 60 m circle with drifting lateral offsets and stops: many
  // revisits, some near the radius. Checked against the contract on a sample of frames.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.5);
  std::vector<Frame> frames;
  double angle = 0.0, t = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const bool stopped = (k / 500) % 7 == 3;
    if (!stopped) angle += 1.0 / 60.0;  // 1 m per frame
    t += 0.1;
    const double r = 60.0 + 3.0 * std::sin(k * 0.001) + (stopped ? 0.0 : 0.2 * noise(rng));
    Frame f = At(t, r * std::cos(angle), r * std::sin(angle), 0.1 * noise(rng));
    if (k % 97 == 5) f.has_position = false;
    frames.push_back(f);
  }
  frames = Indexed(frames);
  GroundTruthOptions options;
  options.min_gap_s = 30.0;
  const GroundTruth gt = GroundTruth::FromPositions(frames, options);
  EXPECT_GT(gt.num_loop_frames(), 15000);
  for (int i = 0; i < 20000; i += 331) {
    bool any = false;
    for (int j = 0; j < i && !any; ++j) any = BruteForceTrueLoop(frames, i, j, options);
    EXPECT_EQ(gt.HasTrueLoop(i), any) << "frame " << i;
    const std::vector<int> loops = gt.TrueLoopsOf(i);
    EXPECT_EQ(loops.empty(), !any) << "frame " << i;
    for (int j : loops) EXPECT_TRUE(gt.IsTrueLoop(i, j));
  }
}

TEST(GroundTruthPairs, LoadsEitherTriangle) {
  EXPECT_EQ(LoadGroundTruthPairs(FixturePath("pairs/NewCollegeGroundTruth.head.pairs.txt")),
            (std::vector<std::pair<int, int>>{{188, 0}, {188, 1}, {188, 2}, {188, 3}}));
  // newcollege_GT is upper-triangular ("0 40"): returned as (later, earlier).
  EXPECT_EQ(LoadGroundTruthPairs(FixturePath("pairs/newcollege_GT.head.pairs.txt")),
            (std::vector<std::pair<int, int>>{{40, 0}, {41, 0}, {42, 0}}));
  TempDir tmp;
  WriteText(tmp / "p.txt", "# c\n5 2\n2 5\n7 7\n\n6 1\n");
  EXPECT_EQ(LoadGroundTruthPairs(tmp / "p.txt"), (std::vector<std::pair<int, int>>{{5, 2}, {6, 1}}));
}

TEST(GroundTruthPairs, ErrorsNameFileAndLine) {
  TempDir tmp;
  WriteText(tmp / "p.txt", "5 2\n6 1 0\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { LoadGroundTruthPairs(tmp / "p.txt"); },
                                      {"p.txt:2: expected 'row col' (two frame numbers), found 3 field(s)"}));
  WriteText(tmp / "p.txt", "# header\n5 -2\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { LoadGroundTruthPairs(tmp / "p.txt"); },
                                      {"p.txt:2: '-2' is not a frame number (an integer >= 0)"}));
  WriteText(tmp / "p.txt", "5 2.5\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { LoadGroundTruthPairs(tmp / "p.txt"); }, {"p.txt:1: '2.5' is not a frame number"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { LoadGroundTruthPairs(tmp / "none.txt"); }, {"none.txt"}));
}

TEST(GroundTruthPairs, ListedPairsAreTheTrueLoops) {
  const GroundTruth gt = GroundTruth::FromPairs({{5, 2}, {6, 1}, {1, 7}}, 10);
  EXPECT_TRUE(gt.IsTrueLoop(5, 2));
  EXPECT_TRUE(gt.IsTrueLoop(2, 5));
  EXPECT_TRUE(gt.IsTrueLoop(7, 1));  // listed as (1, 7)
  EXPECT_FALSE(gt.IsTrueLoop(5, 1));
  EXPECT_TRUE(gt.IsEligible(5, 1));  // every pair of two frames counts
  EXPECT_FALSE(gt.IsEligible(4, 4));
  EXPECT_TRUE(gt.HasTrueLoop(5));
  EXPECT_FALSE(gt.HasTrueLoop(2));  // only as the earlier frame
  EXPECT_TRUE(gt.HasTrueLoop(7));
  EXPECT_EQ(gt.num_loop_frames(), 3);
  EXPECT_EQ(gt.TrueLoopsOf(6), (std::vector<int>{1}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { GroundTruth::FromPairs({{3, 1}, {12, 4}}, 10); },
                                               {"pair 1 (12, 4) names frame 12, outside 0..9"}));
}

TEST(GroundTruthPairs, MappedOntoASubsetOfFramesByDatasetIndex) {
  // A dataset read with stride 2: frames hold dataset indices 0, 2, 4, 6, 8 at 1 s per index.
  std::vector<Frame> frames;
  for (int k = 0; k < 5; ++k) {
    Frame f = Unknown(2.0 * k);
    f.index = 2 * k;
    frames.push_back(f);
  }
  const std::vector<std::pair<int, int>> pairs = {{4, 0}, {3, 0}, {8, 6}, {8, 0}};
  const GroundTruth gt = GroundTruth::FromPairs(pairs, frames, 3.0);
  EXPECT_EQ(gt.num_frames(), 5);
  EXPECT_TRUE(gt.IsTrueLoop(2, 0));    // (4, 0) -> positions (2, 0), 4 s apart
  EXPECT_FALSE(gt.IsTrueLoop(4, 3));   // (8, 6): 2 s apart < min_gap_s, not eligible
  EXPECT_FALSE(gt.IsEligible(4, 3));
  EXPECT_TRUE(gt.IsTrueLoop(4, 0));    // (8, 0)
  EXPECT_FALSE(gt.HasTrueLoop(1));     // (3, 0) names a frame not in the subset
  EXPECT_EQ(gt.num_loop_frames(), 2);  // positions 2 and 4
  frames[1].index = 0;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { GroundTruth::FromPairs(pairs, frames); },
                                               {"frames 0 and 1 have the same dataset index 0"}));
}

}  // namespace
}  // namespace loopdetect
