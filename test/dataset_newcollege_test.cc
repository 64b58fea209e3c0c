#include <cmath>
#include <cstdlib>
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

DatasetOptions NewCollegeOptions(const std::string& root, CameraSide side = CameraSide::kBoth) {
  DatasetOptions options = test::ReaderOptions(DatasetType::kNewCollege, root);
  options.newcollege_side = side;
  return options;
}

std::vector<int> Indices(const Dataset& d) {
  std::vector<int> indices;
  for (const Frame& f : d.frames()) indices.push_back(f.index);
  return indices;
}

TEST(NewCollegeDataset, ReadsImagesAndGpsByImageName) {
  const Dataset d = Dataset::Open(NewCollegeOptions(FixturePath("newcollege")));
  // Images 0001..0006, 1985, 1986; Frame::index = image number - 1 (the published matrices' rows).
  EXPECT_EQ(Indices(d), (std::vector<int>{0, 1, 2, 3, 4, 5, 1984, 1985}));
  ASSERT_TRUE(d.frame(0).has_position);
  EXPECT_DOUBLE_EQ(d.frame(0).position.x(), 526.255972);  // 0001.jpg easting
  EXPECT_DOUBLE_EQ(d.frame(0).position.y(), -725.203722);  // northing
  EXPECT_DOUBLE_EQ(d.frame(0).position.z(), 0.0);
  EXPECT_DOUBLE_EQ(d.frame(5).position.x(), 527.596509);  // 0006.jpg
  EXPECT_FALSE(d.frame(6).has_position);                   // 1985.jpg NaN NaN
  EXPECT_FALSE(d.frame(7).has_position);
  EXPECT_NE(d.frame(6).image_path.find("Images/1985.jpg"), std::string::npos);
  // No times in the dataset (distance-triggered capture): index * default_frame_interval_s.
  EXPECT_DOUBLE_EQ(d.frame(1).timestamp_s, 0.1);
  EXPECT_NEAR(d.frame(6).timestamp_s, 198.4, 1e-9);
  EXPECT_FALSE(d.intrinsics().has_value());
  // 0007.jpg has a GPS row but no image.
  EXPECT_TRUE(HasWarning(d.warnings(), {"ImageCollectionCoordinates.txt: 1 rows name images not in"}));
  const cv::Mat image = d.LoadImage(6);
  ASSERT_EQ(image.type(), CV_8UC1);
  EXPECT_NEAR(image.at<unsigned char>(12, 16), 70, 2);  // 7th fixture image, JPEG
}

TEST(NewCollegeDataset, OddImagesAreLeftEvenAreRight) {
  EXPECT_EQ(Indices(Dataset::Open(NewCollegeOptions(FixturePath("newcollege"), CameraSide::kLeft))),
            (std::vector<int>{0, 2, 4, 1984}));  // 0001, 0003, 0005, 1985
  const Dataset right = Dataset::Open(NewCollegeOptions(FixturePath("newcollege"), CameraSide::kRight));
  EXPECT_EQ(Indices(right), (std::vector<int>{1, 3, 5, 1985}));  // 0002, 0004, 0006, 1986
  // Times follow the image number, so each side keeps the real spacing.
  EXPECT_DOUBLE_EQ(right.frame(1).timestamp_s, 0.3);
  EXPECT_DOUBLE_EQ(right.frame(0).position.x(), 526.456290);  // 0002.jpg
  EXPECT_EQ(ParseCameraSide("Left"), CameraSide::kLeft);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { ParseCameraSide("middle"); }, {"'middle'", "both, left or right"}));
}

TEST(NewCollegeDataset, ImagesMayLieInTheRootItself) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("newcollege");
  for (const auto& entry : std::filesystem::directory_iterator(root + "/Images")) {
    std::filesystem::rename(entry.path(), root + "/" + entry.path().filename().string());
  }
  std::filesystem::remove(root + "/Images");
  const Dataset d = Dataset::Open(NewCollegeOptions(root));
  EXPECT_EQ(d.size(), 8u);
  EXPECT_EQ(d.frame(2).image_path, root + "/0003.jpg");
}

TEST(NewCollegeDataset, RowOrderDoesNotMatterTheNameDoes) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("newcollege");
  WriteText(root + "/ImageCollectionCoordinates.txt",
            "0003.jpg 3.5 -3.5 \r\n0001.jpg 1.5 -1.5 \r\n0002.jpg NaN NaN \r\n");
  const Dataset d = Dataset::Open(NewCollegeOptions(root));
  EXPECT_DOUBLE_EQ(d.frame(0).position.x(), 1.5);
  EXPECT_FALSE(d.frame(1).has_position);
  EXPECT_DOUBLE_EQ(d.frame(2).position.y(), -3.5);
  EXPECT_FALSE(d.frame(3).has_position);  // 0004.jpg has no row
  EXPECT_TRUE(HasWarning(d.warnings(), {"5 images have no row"}));
}

TEST(NewCollegeDataset, MalformedCoordinatesNameFileAndLine) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("newcollege");
  const std::string file = root + "/ImageCollectionCoordinates.txt";
  WriteText(file, "0001.jpg 1 2\n0002.jpg 1 2x\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(NewCollegeOptions(root)); },
                                      {"ImageCollectionCoordinates.txt:2: northing '2x' (column 3) is not a number"}));
  WriteText(file, "0001.jpg 1 2\n\n12x.jpg 1 2\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(NewCollegeOptions(root)); },
                                      {"ImageCollectionCoordinates.txt:3: '12x.jpg' is not a numbered image name"}));
  WriteText(file, "0001.jpg 1 2\n0002.jpg 1 2\n0001.jpg 3 4\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(NewCollegeOptions(root)); },
                                      {"ImageCollectionCoordinates.txt:3: 0001.jpg is listed twice (first on line 1)"}));
  WriteText(file, "0001.jpg 1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(NewCollegeOptions(root)); },
                                      {"ImageCollectionCoordinates.txt:1: expected 'NNNN.jpg easting northing'"}));
  WriteText(file, "0001.jpg inf 2\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(NewCollegeOptions(root)); },
                                      {"ImageCollectionCoordinates.txt:1: easting is inf"}));
}

TEST(NewCollegeDataset, MissingFilesAreNamed) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("newcollege");
  std::filesystem::remove(root + "/ImageCollectionCoordinates.txt");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(NewCollegeOptions(root)); },
                                  {"ImageCollectionCoordinates.txt: no such file (New College image coordinates)"}));
  DatasetOptions options = NewCollegeOptions(root);
  options.newcollege_coordinates_file.clear();  // images only
  EXPECT_FALSE(Dataset::Open(options).has_positions());
  std::filesystem::remove_all(root + "/Images");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(options); }, {root + ": no numbered JPEG images"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(NewCollegeOptions(tmp / "nope")); },
                                  {"nope: no such folder (New College dataset root)"}));
}

TEST(NewCollegeDataset, OptionsForOtherDatasetsAreRejected) {
  DatasetOptions options = NewCollegeOptions(FixturePath("newcollege"));
  options.poses_file = "x.txt";
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); },
                                               {"poses_file is read for kitti and folder datasets only, not newcollege"}));
}

}  // namespace
}  // namespace loopdetect
