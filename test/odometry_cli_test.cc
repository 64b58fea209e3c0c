// loopdetect odometry simulate: the file it writes, what it prints, and that the file read back
// as dataset.odometry_file is the odometry that odometry.simulate gives.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "loopdetect/dataset.h"
#include "loopdetect/odometry_simulation.h"
#include "test/cli_util.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::FixturePath;
using test::Outcome;
using test::RunCli;
using test::Slurp;
using test::TempDir;
using test::WriteText;

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(OdometryCli, WritesWhatTheDatasetSimulatesAndIsDeterministic) {
  TempDir dir;
  const std::string poses = FixturePath("kitti/poses/05.txt");
  const std::string out = dir.file("odometry.txt");
  const Outcome o = RunCli("odometry simulate --poses " + poses + " --seed 3 --scale-error 0.05 --out " + out);
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_TRUE(Contains(o.output, "odometry: 5 poses")) << o.output;
  EXPECT_TRUE(Contains(o.output, "final position error: ")) << o.output;
  EXPECT_TRUE(Contains(o.output, "KITTI segment error: n/a (the path is shorter than 100 m)")) << o.output;
  EXPECT_EQ(test::CountLines(Slurp(out)), 5u);

  // Read back as the KITTI fixture's odometry_file: the same odometry as odometry.simulate with
  // the same options (up to the reader's re-orthonormalisation of the printed rotations).
  DatasetOptions options = test::ReaderOptions(DatasetType::kKitti, FixturePath("kitti"));
  options.odometry_file = out;
  const Dataset from_file = Dataset::Open(options);
  options.odometry_file.clear();
  options.simulate_odometry = true;
  options.odometry_simulation.seed = 3;
  options.odometry_simulation.scale_error = 0.05;
  const Dataset simulated = Dataset::Open(options);
  ASSERT_EQ(from_file.size(), simulated.size());
  for (std::size_t i = 0; i < simulated.size(); ++i) {
    ASSERT_TRUE(from_file.frame(i).has_odometry);
    EXPECT_LT((from_file.frame(i).odometry_position - simulated.frame(i).odometry_position).norm(), 1e-12) << i;
    EXPECT_LT(from_file.frame(i).odometry_orientation.angularDistance(simulated.frame(i).odometry_orientation), 1e-12) << i;
  }

  const std::string again = dir.file("again.txt");
  ASSERT_EQ(RunCli("odometry simulate --poses " + poses + " --seed 3 --scale-error 0.05 --out " + again).exit_code, 0);
  EXPECT_EQ(Slurp(again), Slurp(out));
  ASSERT_EQ(RunCli("odometry simulate --poses " + poses + " --seed 4 --scale-error 0.05 --out " + again).exit_code, 0);
  EXPECT_NE(Slurp(again), Slurp(out));
}

TEST(OdometryCli, PrintsTheSegmentErrorOfAPureScaleError) {
  // A straight 1 km drive of 1 m steps, only a scale error (s drawn from the seed:
  // DrawOdometryBiases): a KITTI segment of nominal length L spans L + 1 m, its end is off by
  // |s - 1| (L + 1) and the metric divides by L; the segments are 90 of 100 m, 80 of 200 m, ...,
  // 20 of 800 m (starts every 10th pose while a + L + 1 <= 1000).
  TempDir dir;
  std::string lines;
  for (int k = 0; k <= 1000; ++k) lines += "1 0 0 0 0 1 0 0 0 0 1 " + std::to_string(k) + "\n";
  WriteText(dir.file("poses.txt"), lines);
  const Outcome o = RunCli("odometry simulate --poses " + dir.file("poses.txt") +
                           " --seed 11 --scale-error 0.02 --heading-drift-deg-per-m 0 --heading-noise-deg-per-sqrt-m 0 "
                           "--translation-noise-m-per-sqrt-m 0 --out " + dir.file("odometry.txt"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  OdometrySimulationOptions options;
  options.seed = 11;
  options.scale_error = 0.02;
  options.heading_drift_deg_per_m = 0.0;
  const double s = DrawOdometryBiases(options).scale_factor;
  double ratio = 0.0;
  for (int length = 100, count = 90; length <= 800; length += 100, count -= 10) ratio += count * (length + 1.0) / length;
  ratio /= 440.0;
  char expected[96];
  std::snprintf(expected, sizeof(expected), "(100..800 m, 440 segments): translation %.3f %%, rotation 0.00000 deg/m",
                100.0 * std::fabs(s - 1.0) * ratio);
  EXPECT_TRUE(Contains(o.output, expected)) << o.output << "\nexpected: " << expected;
  std::snprintf(expected, sizeof(expected), "final position error: %.2f m (%.2f %% of the path)", 1000.0 * std::fabs(s - 1.0),
                100.0 * std::fabs(s - 1.0));
  EXPECT_TRUE(Contains(o.output, expected)) << o.output << "\nexpected: " << expected;
  EXPECT_TRUE(Contains(o.output, "true path 1000.0 m")) << o.output;
}

TEST(OdometryCli, TumPosesAreSampledAtTheGivenTimes) {
  TempDir dir;
  WriteText(dir.file("times.txt"), "1305031102.175304\n1305031102.211214\n");
  const Outcome o = RunCli("odometry simulate --poses " + FixturePath("folder/tum/groundtruth.txt") +
                           " --pose-format tum --times " + dir.file("times.txt") + " --out " + dir.file("odometry.txt"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::string text = Slurp(dir.file("odometry.txt"));
  EXPECT_EQ(test::CountLines(text), 2u);
  // The first line is the first true pose: x = 10 (t - 1305031102), y 1, z 2, identity rotation.
  double m[12];
  ASSERT_EQ(std::sscanf(text.c_str(), "%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &m[0], &m[1], &m[2], &m[3], &m[4],
                        &m[5], &m[6], &m[7], &m[8], &m[9], &m[10], &m[11]),
            12);
  EXPECT_NEAR(m[3], 1.75304, 1e-5);
  EXPECT_NEAR(m[7], 1.0, 1e-12);
  EXPECT_NEAR(m[11], 2.0, 1e-12);
  EXPECT_NEAR(m[0], 1.0, 1e-12);
  WriteText(dir.file("late.txt"), "1305031102.175304\n1305031103.5\n");
  const Outcome late = RunCli("odometry simulate --poses " + FixturePath("folder/tum/groundtruth.txt") +
                              " --pose-format tum --times " + dir.file("late.txt") + " --out " + dir.file("late_odometry.txt"));
  EXPECT_EQ(late.exit_code, 1);
  EXPECT_TRUE(Contains(late.output, dir.file("late.txt") + ": frame 1 (")) << late.output;
  EXPECT_TRUE(Contains(late.output, "has no pose in")) << late.output;
}

TEST(OdometryCli, BadInputNamesTheFileAndLine) {
  TempDir dir;
  WriteText(dir.file("poses.txt"), "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 0 1 0 0 0 0 0 0 0 2\n");
  const Outcome bad = RunCli("odometry simulate --poses " + dir.file("poses.txt") + " --out " + dir.file("o.txt"));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_TRUE(Contains(bad.output, dir.file("poses.txt") + ":2: pose without an orientation")) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("o.txt")));
  const Outcome times = RunCli("odometry simulate --poses " + FixturePath("kitti/poses/05.txt") + " --times " +
                               FixturePath("kitti/sequences/05/times.txt") + " --out " + dir.file("o.txt"));
  EXPECT_EQ(times.exit_code, 2);
  EXPECT_TRUE(Contains(times.output, "--times goes with --pose-format tum")) << times.output;
  const Outcome range = RunCli("odometry simulate --poses " + FixturePath("kitti/poses/05.txt") +
                               " --scale-error -1 --out " + dir.file("o.txt"));
  EXPECT_EQ(range.exit_code, 2);
  EXPECT_TRUE(Contains(range.output, "scale_error must be >= 0")) << range.output;
  EXPECT_EQ(RunCli("odometry simulate --poses " + FixturePath("kitti/poses/05.txt")).exit_code, 2);  // --out missing
}

}  // namespace
}  // namespace loopdetect
