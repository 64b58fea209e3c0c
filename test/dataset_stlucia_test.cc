#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::FixturePath;
using test::HasWarning;
using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

DatasetOptions StLuciaOptions(const std::string& root) { return test::ReaderOptions(DatasetType::kStLucia, root); }

TEST(StLuciaDataset, FramesFolderWithLatLonGps) {
  const Dataset d = Dataset::Open(StLuciaOptions(FixturePath("stlucia")));
  ASSERT_EQ(d.size(), 5u);
  ASSERT_TRUE(d.frame(0).has_position);
  EXPECT_NEAR(d.frame(0).position.norm(), 0.0, 1e-9);  // local frame about the first fix
  // 0.0001 degree of latitude apart: about 11.07 m north, nothing east, a few um of curvature.
  const Eigen::Vector3d step = d.frame(1).position - d.frame(0).position;
  EXPECT_NEAR(step.x(), 0.0, 1e-6);
  EXPECT_NEAR(step.y(), 11.07, 0.02);
  EXPECT_NEAR(step.z(), 0.0, 1e-4);
  EXPECT_NEAR((d.frame(4).position - d.frame(0).position).norm(), 4 * step.norm(), 1e-3);
  EXPECT_DOUBLE_EQ(d.frame(3).timestamp_s, 0.3);  // no times in a frames folder
  EXPECT_EQ(d.LoadImage(4).at<unsigned char>(12, 16), 50);
}

TEST(StLuciaDataset, VideoWithOneGpsRowPerFrame) {
  TempDir tmp;
  const std::string root = tmp / "run";
  std::filesystem::create_directories(root);
  if (!test::WriteTestVideo(root + "/webcam_video.avi", 6, 15.0)) GTEST_SKIP() << "no MJPG video writer in this OpenCV";
  std::string gps;
  for (int k = 0; k < 6; ++k) gps += "27.4975" + std::to_string(k) + ",153.0123\n";
  WriteText(root + "/fGPS.txt", gps);
  const Dataset d = Dataset::Open(StLuciaOptions(root));
  ASSERT_EQ(d.size(), 6u);
  EXPECT_NEAR(d.frame(3).timestamp_s, 3.0 / 15.0, 1e-6);  // container times, 15 fps
  EXPECT_EQ(d.frame(3).image_path, root + "/webcam_video.avi#3");
  EXPECT_NEAR(d.frame(2).position.y(), 2 * 1.107, 0.01);
  EXPECT_NEAR(d.LoadImage(5).at<unsigned char>(12, 16), 60, 3);
  EXPECT_NEAR(d.LoadImage(1).at<unsigned char>(12, 16), 20, 3);  // back: a seek
}

TEST(StLuciaDataset, FewerGpsRowsThanFramesSaysBothCounts) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("stlucia");
  WriteText(root + "/fGPS.txt", "27.4975,153.0123\n27.4976,153.0123\n27.4977,153.0123\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(StLuciaOptions(root)); },
                                      {"fGPS.txt: 3 poses for 5 frames", "images in"}));
}

TEST(StLuciaDataset, MalformedGpsNamesFileAndLine) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("stlucia");
  WriteText(root + "/fGPS.txt", "27.4975,153.0123\n27.49x,153.0123\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(StLuciaOptions(root)); },
                                      {"fGPS.txt:2: latitude '27.49x' (column 1) is not a number"}));
  WriteText(root + "/fGPS.txt", "27.4975,153.0123\n95.0,153.0123\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(StLuciaOptions(root)); },
                                      {"fGPS.txt:2: latitude 95 is outside [-90, 90] degrees"}));
  WriteText(root + "/fGPS.txt", "27.4975\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(StLuciaOptions(root)); },
                                      {"fGPS.txt:1: longitude expected in column 2, but the line has 1 field(s)"}));
}

TEST(StLuciaDataset, GpsDropOutsGiveFramesWithoutPosition) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("stlucia");
  WriteText(root + "/fGPS.txt", "NaN,NaN\n27.4975,153.0123\nnan,153.0123\n27.4977,153.0123\n27.4978,153.0123\n");
  const Dataset d = Dataset::Open(StLuciaOptions(root));
  EXPECT_FALSE(d.frame(0).has_position);
  EXPECT_TRUE(d.frame(1).has_position);
  EXPECT_NEAR(d.frame(1).position.norm(), 0.0, 1e-9);  // first valid fix is the origin
  EXPECT_FALSE(d.frame(2).has_position);
  EXPECT_NEAR(d.frame(3).position.y(), 2 * 11.07, 0.05);  // 0.0002 degree north of the origin fix
}

TEST(StLuciaDataset, ConfigurableMetricColumns) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("stlucia");
  // "id northing easting", space separated, one header line.
  WriteText(root + "/utm.txt", "frame northing easting\n0 100 7\n1 110 7\n2 120 7\n3 130 7\n4 140 7\n");
  DatasetOptions options = StLuciaOptions(root);
  options.stlucia_gps_file = "utm.txt";
  options.stlucia_gps_columns.delimiter = ' ';
  options.stlucia_gps_columns.header_lines = 1;
  options.stlucia_gps_columns.coordinates = CoordinateKind::kMetric;
  options.stlucia_gps_columns.x_column = 2;
  options.stlucia_gps_columns.y_column = 1;
  const Dataset d = Dataset::Open(options);
  EXPECT_DOUBLE_EQ(d.frame(2).position.x(), 7.0);
  EXPECT_DOUBLE_EQ(d.frame(2).position.y(), 120.0);
  // A time column means matching by time, which a frames folder (no times) cannot do.
  options.stlucia_gps_columns.time_column = 0;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); },
                                               {"utm.txt: timestamped poses are matched to frames by time",
                                                "no recorded times"}));
  options.stlucia_gps_columns.time_column = 1;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { options.Check(); },
                                               {"stlucia_gps_columns", "must name different columns"}));
}

TEST(StLuciaDataset, NeitherVideoNorFramesIsAnError) {
  TempDir tmp;
  std::filesystem::create_directories(tmp / "run");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(StLuciaOptions(tmp / "run")); },
                                  {"webcam_video.avi", "frames", "St. Lucia run folder"}));
  TempDir tmp2;
  const std::string root = tmp2.CopyFixture("stlucia");
  std::filesystem::remove(root + "/fGPS.txt");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(StLuciaOptions(root)); }, {"fGPS.txt: no such file (St. Lucia GPS)"}));
  DatasetOptions options = StLuciaOptions(root);
  options.stlucia_gps_file.clear();
  EXPECT_FALSE(Dataset::Open(options).has_positions());
}

}  // namespace
}  // namespace loopdetect
