// Odometry of dataset frames: dataset.odometry_file (KITTI by Frame::index, TUM by time) on the
// fixture datasets, and odometry simulated from the dataset's own poses.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/odometry_simulation.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::FixturePath;
using test::HasWarning;
using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

// Odometry written for the test: line k has the rotation k * 0.1 rad about y and the
// translation (k, 10 k, 100 k), so a frame's odometry tells which line it came from.
Eigen::Matrix3d LineRotation(int k) { return Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Vector3d LineTranslation(int k) { return Eigen::Vector3d(k, 10.0 * k, 100.0 * k); }

std::string KittiLine(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  char line[512];
  std::snprintf(line, sizeof(line), "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", r(0, 0),
                r(0, 1), r(0, 2), t.x(), r(1, 0), r(1, 1), r(1, 2), t.y(), r(2, 0), r(2, 1), r(2, 2), t.z());
  return line;
}

std::string OdometryLines(int count) {
  std::string text;
  for (int k = 0; k < count; ++k) text += KittiLine(LineRotation(k), LineTranslation(k));
  return text;
}

void ExpectOdometryOfLine(const Frame& f, int line) {
  ASSERT_TRUE(f.has_odometry) << "frame " << f.index;
  EXPECT_LT((f.odometry_position - LineTranslation(line)).norm(), 1e-9) << "frame " << f.index;
  EXPECT_LT((f.odometry_orientation.toRotationMatrix() - LineRotation(line)).cwiseAbs().maxCoeff(), 1e-9)
      << "frame " << f.index;
}

DatasetOptions Kitti() {
  DatasetOptions options = test::ReaderOptions(DatasetType::kKitti, FixturePath("kitti"));
  options.sequence = "05";
  return options;
}

TEST(DatasetOdometry, KittiLinesPairWithFrameIndexThroughStartAndStride) {
  TempDir dir;
  DatasetOptions options = Kitti();
  options.odometry_file = dir.file("odometry.txt");
  WriteText(options.odometry_file, OdometryLines(5));
  const Dataset all = Dataset::Open(options);
  ASSERT_EQ(all.size(), 5u);
  for (const Frame& f : all.frames()) ExpectOdometryOfLine(f, f.index);
  EXPECT_TRUE(all.warnings().empty()) << all.warnings().front();

  options.start = 1;
  options.stride = 2;
  const Dataset selected = Dataset::Open(options);
  ASSERT_EQ(selected.size(), 2u);
  EXPECT_EQ(selected.frame(0).index, 1);
  ExpectOdometryOfLine(selected.frame(0), 1);
  ExpectOdometryOfLine(selected.frame(1), 3);
  // The ground truth is the fixture's poses/05.txt, untouched by the odometry (line 4 of it).
  EXPECT_DOUBLE_EQ(selected.frame(1).position.x(), -0.007831705);
  EXPECT_DOUBLE_EQ(selected.frame(1).position.z(), 1.689225);

  // Without odometry_file nothing has odometry.
  options.odometry_file.clear();
  const Dataset without = Dataset::Open(options);
  for (const Frame& f : without.frames()) EXPECT_FALSE(f.has_odometry);
}

TEST(DatasetOdometry, ExtraLinesAreAWarningFewerAnErrorNamingFileAndLine) {
  TempDir dir;
  DatasetOptions options = Kitti();
  options.odometry_file = dir.file("odometry.txt");
  WriteText(options.odometry_file, OdometryLines(7));
  EXPECT_TRUE(HasWarning(Dataset::Open(options).warnings(), {options.odometry_file, "7 odometry poses", "ignored"}));

  // Line k = dataset frame k of the full sequence: selecting the first frames does not make
  // a short file fit (as for poses_file).
  WriteText(options.odometry_file, "# odometry\n" + OdometryLines(3));
  options.max_frames = 2;
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); },
                                      {options.odometry_file + ":4:", "3 odometry poses", "frames up to 4"}));
  WriteText(options.odometry_file, "");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {options.odometry_file, "no odometry poses"}));
}

TEST(DatasetOdometry, MalformedLinesAndBlocksThatAreNoRotationAreErrors) {
  TempDir dir;
  DatasetOptions options = Kitti();
  options.odometry_file = dir.file("odometry.txt");
  std::string lines = OdometryLines(5);
  // Line 2 loses its last number.
  std::string short_line = lines;
  const std::size_t second_end = short_line.find('\n', short_line.find('\n') + 1);
  short_line.erase(short_line.rfind(' ', second_end), second_end - short_line.rfind(' ', second_end));
  WriteText(options.odometry_file, short_line);
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {options.odometry_file + ":2:", "expected 12 numbers"}));
  // Line 4 with an all-zero 3x3 block ("unknown" in some tools): the poses reader takes it as a
  // pose without orientation, odometry refuses it.
  WriteText(options.odometry_file, OdometryLines(3) + KittiLine(Eigen::Matrix3d::Zero(), LineTranslation(3)) +
                                       KittiLine(LineRotation(4), LineTranslation(4)));
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {options.odometry_file + ":4:", "no rotation"}));
  WriteText(options.odometry_file, OdometryLines(4) + "1 0 0 x 0 1 0 0 0 0 1 0\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {options.odometry_file + ":5:", "not a number"}));
  options.odometry_file = dir.file("missing.txt");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(options); }, {dir.file("missing.txt")}));
  options.odometry_format = PoseFormat::kCsv;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); }, {"odometry_format must be kitti or tum"}));
}

TEST(DatasetOdometry, TumOdometryIsMatchedByTimestamp) {
  // folder/tum: images at 1305031102.175304, .211214, .243211 s; its groundtruth.txt has
  // x = 10 (t - 1305031102) every 0.01 s and the identity rotation, so interpolated odometry is
  // x = 10 (t - 1305031102) at each image's own time.
  DatasetOptions options = test::ReaderOptions(DatasetType::kFolder, FixturePath("folder/tum"));
  options.timestamps_from_filenames = true;
  options.odometry_file = FixturePath("folder/tum/groundtruth.txt");
  options.odometry_format = PoseFormat::kTum;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 3u);
  const double times[] = {0.175304, 0.211214, 0.243211};
  for (std::size_t i = 0; i < 3; ++i) {
    const Frame& f = d.frame(i);
    ASSERT_TRUE(f.has_odometry);
    EXPECT_NEAR(f.odometry_position.x(), 10.0 * times[i], 1e-5);
    EXPECT_NEAR(f.odometry_position.y(), 1.0, 1e-12);
    EXPECT_NEAR(f.odometry_position.z(), 2.0, 1e-12);
    EXPECT_NEAR(f.odometry_orientation.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-12);
    EXPECT_FALSE(f.has_position);  // no poses_file: the odometry is no ground truth
  }

  TempDir dir;
  options.odometry_file = dir.file("odometry_tum.txt");
  // Samples only up to .2200 s: the third image (.243211 s) is 0.023 s past them, within the
  // 0.05 s tolerance; at 0.01 s tolerance it gets no odometry, with a warning.
  WriteText(options.odometry_file,
            "1305031102.17 0 0 0 0 0 0 1\n1305031102.19 1 0 0 0 0 0 1\n1305031102.22 2 0 0 0 0 0 1\n");
  options.pose_time_tolerance_s = 0.01;
  const Dataset partial = Dataset::Open(options);
  EXPECT_TRUE(partial.frame(0).has_odometry);
  EXPECT_TRUE(partial.frame(1).has_odometry);
  EXPECT_FALSE(partial.frame(2).has_odometry);
  EXPECT_TRUE(HasWarning(partial.warnings(), {options.odometry_file, "1 of 3 frames", "no odometry"}));

  WriteText(options.odometry_file, "1305031102.17 0 0 0 0 0 0 1\n1305031102.19 1 0 0 0 0 0 0\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {options.odometry_file + ":2:", "zero quaternion"}));

  // Frames without recorded times cannot be matched by time.
  options.timestamps_from_filenames = false;
  options.odometry_file = FixturePath("folder/tum/groundtruth.txt");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); }, {"groundtruth.txt", "no recorded times"}));
}

TEST(DatasetOdometry, NewCollegeSidesTakeTheLinesOfTheirImageNumbers) {
  // Images 0001..0006, 1985, 1986 (Frame::index = number - 1); left = odd numbers.
  TempDir dir;
  DatasetOptions options = test::ReaderOptions(DatasetType::kNewCollege, FixturePath("newcollege"));
  options.newcollege_side = CameraSide::kLeft;
  options.odometry_file = dir.file("odometry.txt");
  WriteText(options.odometry_file, OdometryLines(1985));  // lines for dataset frames 0..1984
  const Dataset left = Dataset::Open(options);
  ASSERT_EQ(left.size(), 4u);
  ExpectOdometryOfLine(left.frame(0), 0);
  ExpectOdometryOfLine(left.frame(1), 2);
  ExpectOdometryOfLine(left.frame(2), 4);
  ExpectOdometryOfLine(left.frame(3), 1984);  // 1985.jpg
  options.stride = 2;
  const Dataset strided = Dataset::Open(options);
  ASSERT_EQ(strided.size(), 2u);
  ExpectOdometryOfLine(strided.frame(1), 4);  // 0005.jpg
  // Both sides need 1986 lines (1986.jpg is dataset frame 1985).
  options.newcollege_side = CameraSide::kBoth;
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); },
                                      {options.odometry_file + ":1985:", "frames up to 1985"}));
}

TEST(DatasetOdometry, EveryDatasetTypeAcceptsAnOdometryFile) {
  TempDir dir;
  DatasetOptions options = test::ReaderOptions(DatasetType::kStLucia, FixturePath("stlucia"));
  options.odometry_file = dir.file("odometry.txt");
  WriteText(options.odometry_file, OdometryLines(5));
  const Dataset stlucia = Dataset::Open(options);
  ASSERT_EQ(stlucia.size(), 5u);
  ExpectOdometryOfLine(stlucia.frame(4), 4);
  options.type = DatasetType::kFolder;
  options.root = FixturePath("folder/plain");
  const Dataset folder = Dataset::Open(options);
  ASSERT_EQ(folder.size(), 3u);
  ExpectOdometryOfLine(folder.frame(2), 2);  // img_10.png, third in natural order
  for (DatasetType type : {DatasetType::kKitti, DatasetType::kNewCollege, DatasetType::kVideo}) {
    options.type = type;
    EXPECT_NO_THROW(options.Check()) << DatasetTypeName(type);
  }
}

Eigen::Isometry3d TruePose(const Frame& f) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = f.orientation.toRotationMatrix();
  pose.translation() = f.position;
  return pose;
}

TEST(DatasetOdometry, SimulatedFromTheDatasetsOwnPoses) {
  DatasetOptions options = Kitti();
  options.simulate_odometry = true;
  options.odometry_simulation.seed = 4;
  options.odometry_simulation.scale_error = 0.1;  // large, so that 2 m of path show it
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 5u);
  // What SimulateOdometry gives for the frames' true poses (those of poses/05.txt).
  std::vector<Eigen::Isometry3d> truth;
  for (const Frame& f : d.frames()) truth.push_back(TruePose(f));
  const std::vector<Eigen::Isometry3d> expected = SimulateOdometry(truth, options.odometry_simulation);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const Frame& f = d.frame(i);
    ASSERT_TRUE(f.has_odometry);
    EXPECT_LT((f.odometry_position - expected[i].translation()).norm(), 1e-12);
    EXPECT_LT(f.odometry_orientation.angularDistance(Eigen::Quaterniond(expected[i].linear())), 1e-12);
  }
  EXPECT_EQ(d.frame(0).odometry_position, d.frame(0).position);  // starts at the first true pose
  const double s = DrawOdometryBiases(options.odometry_simulation).scale_factor;
  const double true_length = (d.frame(4).position - d.frame(0).position).norm();
  EXPECT_NEAR((d.frame(4).odometry_position - d.frame(0).odometry_position).norm(), s * true_length, 0.01);

  // Simulated over the full sequence: frame 3's odometry does not depend on start / stride.
  options.start = 1;
  options.stride = 2;
  const Dataset selected = Dataset::Open(options);
  EXPECT_EQ(selected.frame(1).index, 3);
  EXPECT_EQ(selected.frame(1).odometry_position, d.frame(3).odometry_position);

  // No noise: the odometry is the truth.
  options.odometry_simulation.scale_error = 0.0;
  options.odometry_simulation.heading_drift_deg_per_m = 0.0;
  options.odometry_simulation.heading_noise_deg_per_sqrt_m = 0.0;
  options.odometry_simulation.translation_noise_m_per_sqrt_m = 0.0;
  const Dataset exact = Dataset::Open(options);
  for (const Frame& f : exact.frames()) {
    EXPECT_LT((f.odometry_position - f.position).norm(), 1e-12);
    EXPECT_LT(f.odometry_orientation.angularDistance(f.orientation), 1e-9);
  }
}

TEST(DatasetOdometry, SimulationNeedsOrientedPosesAndExcludesAnOdometryFile) {
  DatasetOptions options = test::ReaderOptions(DatasetType::kNewCollege, FixturePath("newcollege"));
  options.simulate_odometry = true;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); },
                                               {"odometry.simulate", "true poses with orientation", "8 frames"}));
  options = Kitti();
  options.simulate_odometry = true;
  options.odometry_file = FixturePath("kitti/poses/05.txt");
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); },
                                               {"odometry_file and simulate_odometry", "set only one"}));
  options.odometry_file.clear();
  options.odometry_simulation.scale_error = -1.0;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); }, {"odometry_simulation", "scale_error"}));
}

}  // namespace
}  // namespace loopdetect
