#include <cmath>

#include <gtest/gtest.h>

#include "loopdetect/dataset/geodetic.h"
#include "loopdetect/errors.h"
#include "loopdetect/pose_formats.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::FixturePath;
using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

TEST(KittiPoses, ReadsTheTranslationColumnOfRealPoses) {
  const std::vector<PoseSample> poses = ReadKittiPoses(FixturePath("kitti/poses/05.txt"));
  ASSERT_EQ(poses.size(), 5u);
  EXPECT_FALSE(poses[0].has_timestamp);
  EXPECT_TRUE(poses[1].has_position);
  EXPECT_DOUBLE_EQ(poses[1].position.x(), 0.003499723);
  EXPECT_DOUBLE_EQ(poses[1].position.y(), -0.009789328);
  EXPECT_DOUBLE_EQ(poses[1].position.z(), 0.5653511);
  EXPECT_EQ(poses[4].line, 5);
}

TEST(KittiPoses, ToleratesCrlfBlankLinesAndComments) {
  TempDir tmp;
  WriteText(tmp / "p.txt", "# header\r\n1 0 0 1 0 1 0 2 0 0 1 3\r\n\r\n  1 0 0 4 0 1 0 5 0 0 1 6  \r\n");
  const std::vector<PoseSample> poses = ReadKittiPoses(tmp / "p.txt");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].line, 4);
  EXPECT_DOUBLE_EQ(poses[1].position.z(), 6.0);
}

TEST(KittiPoses, ReadsTheRotationBlock) {
  TempDir tmp;
  // 90 degrees about the camera's y axis: x_world = z_camera, z_world = -x_camera (hand-written);
  // a zero block has no orientation.
  WriteText(tmp / "p.txt", "0 0 1 5 0 1 0 6 -1 0 0 7\n0 0 0 1 0 0 0 2 0 0 0 3\n");
  const std::vector<PoseSample> poses = ReadKittiPoses(tmp / "p.txt");
  ASSERT_EQ(poses.size(), 2u);
  ASSERT_TRUE(poses[0].has_orientation);
  const Eigen::Vector3d axis_z = poses[0].orientation * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(axis_z.x(), 1.0, 1e-12);
  EXPECT_NEAR(axis_z.z(), 0.0, 1e-12);
  EXPECT_NEAR((poses[0].orientation * Eigen::Vector3d::UnitX()).z(), -1.0, 1e-12);
  EXPECT_FALSE(poses[1].has_orientation);
  EXPECT_TRUE(poses[1].has_position);
}

TEST(TumTrajectory, NormalisesTheQuaternion) {
  TempDir tmp;
  // qx qy qz qw = (0, 0, 2, 2): 90 degrees about z once normalised; all zero: no orientation.
  WriteText(tmp / "t.txt", "1.0 0 0 0 0 0 2 2\n2.0 1 0 0 0 0 0 0\n");
  const std::vector<PoseSample> poses = ReadTumTrajectory(tmp / "t.txt");
  ASSERT_EQ(poses.size(), 2u);
  ASSERT_TRUE(poses[0].has_orientation);
  EXPECT_NEAR(poses[0].orientation.norm(), 1.0, 1e-12);
  EXPECT_NEAR((poses[0].orientation * Eigen::Vector3d::UnitX()).y(), 1.0, 1e-12);
  EXPECT_FALSE(poses[1].has_orientation);
}

TEST(KittiPoses, ErrorsNameFileAndLine) {
  TempDir tmp;
  WriteText(tmp / "p.txt", "1 0 0 1 0 1 0 2 0 0 1 3\n1 0 0 1 0 1 0 2 0 0 1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadKittiPoses(tmp / "p.txt"); },
                                      {"p.txt:2: expected 12 numbers (a 3x4 camera-to-world pose, row-major), found 11"}));
  WriteText(tmp / "p.txt", "1 0 0 1 0 1 0 2 0 0 1 -nan\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadKittiPoses(tmp / "p.txt"); },
                                      {"p.txt:1: pose entry is -nan (column 12); a finite number is required"}));
  WriteText(tmp / "p.txt", "1 0 0 1 0 1 0 2 0 0 1 1e999\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadKittiPoses(tmp / "p.txt"); }, {"p.txt:1: pose entry '1e999'"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { ReadKittiPoses(tmp / "none.txt"); }, {"none.txt: cannot open"}));
}

TEST(TumTrajectory, ReadsTimesAndPositions) {
  const std::vector<PoseSample> poses = ReadTumTrajectory(FixturePath("folder/tum/groundtruth.txt"));
  ASSERT_EQ(poses.size(), 9u);
  EXPECT_TRUE(poses[0].has_timestamp);
  EXPECT_DOUBLE_EQ(poses[0].timestamp_s, 1305031102.17);
  EXPECT_DOUBLE_EQ(poses[0].position.x(), 1.7);
  EXPECT_DOUBLE_EQ(poses[0].position.z(), 2.0);
  EXPECT_EQ(poses[0].line, 3);  // after two comment lines
}

TEST(TumTrajectory, ErrorsNameFileAndLine) {
  TempDir tmp;
  WriteText(tmp / "gt.txt", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadTumTrajectory(tmp / "gt.txt"); },
                                      {"gt.txt:2: expected 8 numbers (timestamp tx ty tz qx qy qz qw), found 7"}));
  WriteText(tmp / "gt.txt", "1.0 0 0 0 0 0 0 1\n# gap\n2.0 0 0 0 0 0 0 1\n1.5 0 0 0 0 0 0 1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadTumTrajectory(tmp / "gt.txt"); },
                                      {"gt.txt:4: time 1.5 s is not after 2 s on line 3; times must increase"}));
  WriteText(tmp / "gt.txt", "1.0 0 nan 0 0 0 0 1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadTumTrajectory(tmp / "gt.txt"); }, {"gt.txt:1: ty is nan"}));
}

TEST(CsvPositions, HeaderDelimiterAndNan) {
  TempDir tmp;
  WriteText(tmp / "a.csv", "t,x,y,z\n0.0,1,2,3\n0.5, 4 ,5,6\n1.0,NaN,NaN,0\n");
  CsvColumns columns;
  columns.time_column = 0;
  columns.x_column = 1;
  columns.y_column = 2;
  columns.z_column = 3;
  const std::vector<PoseSample> rows = ReadCsvPositions(tmp / "a.csv", columns);
  ASSERT_EQ(rows.size(), 3u);  // header skipped: no number in any used column
  EXPECT_DOUBLE_EQ(rows[1].timestamp_s, 0.5);
  EXPECT_DOUBLE_EQ(rows[1].position.x(), 4.0);  // fields are trimmed
  EXPECT_DOUBLE_EQ(rows[1].position.z(), 6.0);
  EXPECT_FALSE(rows[2].has_position);
  EXPECT_EQ(rows[2].line, 4);

  WriteText(tmp / "b.txt", "junk line 1\njunk line 2\n7\t8 9\n");
  CsvColumns spaces;
  spaces.delimiter = ' ';
  spaces.header_lines = 2;
  spaces.x_column = 2;
  spaces.y_column = 0;
  const std::vector<PoseSample> b = ReadCsvPositions(tmp / "b.txt", spaces);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_DOUBLE_EQ(b[0].position.x(), 9.0);
  EXPECT_DOUBLE_EQ(b[0].position.y(), 7.0);
  EXPECT_DOUBLE_EQ(b[0].position.z(), 0.0);
}

TEST(CsvPositions, ErrorsNameFileAndLine) {
  TempDir tmp;
  CsvColumns columns;
  columns.time_column = 0;
  columns.x_column = 1;
  columns.y_column = 2;
  WriteText(tmp / "a.csv", "0,1,2\n1,1,2\n1,1,2\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadCsvPositions(tmp / "a.csv", columns); },
                                      {"a.csv:3: time 1 s is not after 1 s on line 2"}));
  WriteText(tmp / "a.csv", "0,1,2\nnan,1,2\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadCsvPositions(tmp / "a.csv", columns); },
                                      {"a.csv:2: time is nan (column 1); a finite number is required"}));
  WriteText(tmp / "a.csv", "0,1,2\n1,1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadCsvPositions(tmp / "a.csv", columns); },
                                      {"a.csv:2: y expected in column 3, but the line has 2 field(s)"}));
  columns.z_column = 1;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ReadCsvPositions(tmp / "a.csv", columns); },
                                               {"must name different columns"}));
  CsvColumns bad;
  bad.header_lines = -1;
  bad.x_column = -2;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { bad.Check(); }, {"header_lines must be >= 0", "x_column must be >= 0"}));
}

TEST(CsvPositions, LatLonBecomesLocalEastNorthUpMetres) {
  TempDir tmp;
  // On the equator one degree of longitude is 111319.49 m of arc (WGS84 a * pi / 180).
  WriteText(tmp / "g.csv", "0,0\n0,0.001\n0.001,0\n");
  CsvColumns columns;
  columns.coordinates = CoordinateKind::kLatLonDegrees;
  const std::vector<PoseSample> rows = ReadCsvPositions(tmp / "g.csv", columns);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_NEAR(rows[0].position.norm(), 0.0, 1e-9);
  EXPECT_NEAR(rows[1].position.x(), 111.31949, 1e-3);  // east
  EXPECT_NEAR(rows[1].position.y(), 0.0, 1e-6);
  EXPECT_NEAR(rows[2].position.y(), 110.574, 1e-3);  // north: meridian arc at the equator
  EXPECT_NEAR(rows[2].position.x(), 0.0, 1e-6);
  const internal::LocalTangentPlane plane(-27.5, 153.0, 0.0);
  EXPECT_NEAR(plane.ToEnu(-27.5, 153.0, 10.0).z(), 10.0, 1e-9);  // up
  WriteText(tmp / "g.csv", "0,0\n0,181\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadCsvPositions(tmp / "g.csv", columns); },
                                      {"g.csv:2: longitude 181 is outside [-180, 180] degrees"}));
}

TEST(TimesFile, OneIncreasingTimePerLine) {
  const std::vector<double> times = ReadTimes(FixturePath("kitti/sequences/05/times.txt"));
  ASSERT_EQ(times.size(), 5u);
  EXPECT_DOUBLE_EQ(times[4], 0.4169786);
  TempDir tmp;
  WriteText(tmp / "t.txt", "0.000000e+00\n1.036690e-01\n");  // KITTI's own spelling
  EXPECT_DOUBLE_EQ(ReadTimes(tmp / "t.txt")[1], 0.103669);
  WriteText(tmp / "t.txt", "0\n0.1 0.2\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadTimes(tmp / "t.txt"); },
                                      {"t.txt:2: expected 1 numbers (one time in seconds per line), found 2"}));
  WriteText(tmp / "t.txt", "0\n0.1\n0.1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadTimes(tmp / "t.txt"); }, {"t.txt:3: time 0.1 s is not after 0.1 s on line 2"}));
  WriteText(tmp / "t.txt", "0\nx\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadTimes(tmp / "t.txt"); }, {"t.txt:2: time 'x' (column 1) is not a number"}));
}

TEST(PoseFormatNames, ParseAndName) {
  EXPECT_EQ(ParsePoseFormat("KITTI"), PoseFormat::kKitti);
  EXPECT_EQ(ParsePoseFormat("tum"), PoseFormat::kTum);
  EXPECT_EQ(ParsePoseFormat("csv"), PoseFormat::kCsv);
  for (PoseFormat f : {PoseFormat::kKitti, PoseFormat::kTum, PoseFormat::kCsv}) {
    EXPECT_EQ(ParsePoseFormat(PoseFormatName(f)), f);
  }
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { ParsePoseFormat("g2o"); }, {"'g2o'", "kitti, tum or csv"}));
}

}  // namespace
}  // namespace loopdetect
