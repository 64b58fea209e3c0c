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

DatasetOptions KittiOptions(const std::string& root, const std::string& sequence = "05") {
  DatasetOptions options = test::ReaderOptions(DatasetType::kKitti, root);
  options.sequence = sequence;
  return options;
}

TEST(KittiDataset, ReadsFramesTimesPosesAndCalibration) {
  const Dataset d = Dataset::Open(KittiOptions(FixturePath("kitti")));
  ASSERT_EQ(d.size(), 5u);
  EXPECT_TRUE(d.warnings().empty()) << d.warnings().front();
  const Frame& f = d.frame(3);
  EXPECT_EQ(f.index, 3);
  EXPECT_DOUBLE_EQ(f.timestamp_s, 0.3127291);
  EXPECT_NE(f.image_path.find("sequences/05/image_0/000003.png"), std::string::npos) << f.image_path;
  ASSERT_TRUE(f.has_position);
  EXPECT_DOUBLE_EQ(f.position.x(), -0.007831705);  // translation column of the 3x4 pose
  EXPECT_DOUBLE_EQ(f.position.y(), -0.04141091);
  EXPECT_DOUBLE_EQ(f.position.z(), 1.689225);
  EXPECT_TRUE(d.has_positions());
  ASSERT_TRUE(d.intrinsics().has_value());
  EXPECT_DOUBLE_EQ(d.intrinsics()->fx, 707.0912);
  EXPECT_DOUBLE_EQ(d.intrinsics()->fy, 707.0912);
  EXPECT_DOUBLE_EQ(d.intrinsics()->cx, 601.8873);
  EXPECT_DOUBLE_EQ(d.intrinsics()->cy, 183.1104);

  const cv::Mat image = d.LoadImage(2);
  EXPECT_EQ(image.cols, 32);
  EXPECT_EQ(image.rows, 24);
  EXPECT_EQ(image.type(), CV_8UC1);
  EXPECT_EQ(image.at<unsigned char>(12, 16), 30);  // frame 2 of the fixture is grey 30
}

TEST(KittiDataset, TestSequenceWithoutPosesHasNoPositions) {
  const Dataset d = Dataset::Open(KittiOptions(FixturePath("kitti"), "11"));
  EXPECT_EQ(d.size(), 3u);
  EXPECT_FALSE(d.has_positions());
  EXPECT_TRUE(HasWarning(d.warnings(), {"poses/11.txt", "missing", "00-10"}));
}

TEST(KittiDataset, SelectionKeepsDatasetIndices) {
  DatasetOptions options = KittiOptions(FixturePath("kitti"));
  options.start = 1;
  options.stride = 2;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d.frame(0).index, 1);
  EXPECT_EQ(d.frame(1).index, 3);
  EXPECT_EQ(d.LoadImage(1).at<unsigned char>(12, 16), 40);
  options.max_frames = 1;
  EXPECT_EQ(Dataset::Open(options).size(), 1u);
  options.start = 5;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); }, {"start 5", "5 frames"}));
}

TEST(KittiDataset, MissingFoldersNameThePath) {
  EXPECT_TRUE(ThrowsWith<IoError>([] { Dataset::Open(KittiOptions("/nonexistent/kitti")); },
                                  {"/nonexistent/kitti", "no such folder", "KITTI dataset root"}));
  EXPECT_TRUE(ThrowsWith<IoError>([] { Dataset::Open(KittiOptions(FixturePath("kitti"), "07")); },
                                  {"sequences/07", "no such folder", "KITTI sequence 07"}));
  DatasetOptions options = KittiOptions(FixturePath("kitti"));
  options.kitti_camera = "image_2";
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(options); }, {"sequences/05/image_2", "no such folder"}));
}

TEST(KittiDataset, MissingImageIsAnErrorOrSkipped) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  std::filesystem::remove(root + "/sequences/05/image_0/000002.png");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(KittiOptions(root)); },
                                  {"image_0/000002.png: missing image (dataset frame 2)"}));
  DatasetOptions options = KittiOptions(root);
  options.skip_unreadable_frames = true;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d.frame(2).index, 3);
  EXPECT_TRUE(HasWarning(d.warnings(), {"000002.png", "missing image", "skipped"}));
}

TEST(KittiDataset, CorruptImageIsAnErrorOrSkipped) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  WriteText(root + "/sequences/05/image_0/000001.png", "this is not a PNG");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(KittiOptions(root)); }, {"000001.png", "not a decodable image"}));
  DatasetOptions options = KittiOptions(root);
  options.skip_unreadable_frames = true;
  const Dataset d = Dataset::Open(options);
  EXPECT_EQ(d.size(), 4u);
  EXPECT_EQ(d.frame(1).index, 2);
}

TEST(KittiDataset, ImageRemovedAfterOpenFailsInLoadImage) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  const Dataset d = Dataset::Open(KittiOptions(root));
  const std::string images = root + "/sequences/05/image_0/";
  std::filesystem::remove(images + "000004.png");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { d.LoadImage(4); }, {images + "000004.png: missing image (dataset frame 4)"}));
  WriteText(images + "000003.png", "\x89PNG truncated");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { d.LoadImage(3); },
                                  {images + "000003.png: not a decodable image (unknown or corrupt header) (dataset frame 3)"}));
  const std::string png = test::ReadText(images + "000002.png");
  WriteText(images + "000002.png", png.substr(0, png.size() / 2));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { d.LoadImage(2); },
                                  {images + "000002.png: truncated PNG (no IEND chunk at its end) (dataset frame 2)"}));
  // Signature and end chunk intact, nothing decodable between them.
  WriteText(images + "000001.png", png.substr(0, 8) + std::string(200, 'x') + png.substr(png.size() - 12));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { d.LoadImage(1); }, {images + "000001.png: cannot decode image (dataset frame 1)"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { d.LoadImage(5); }, {"frame 5 is out of range", "5 frames"}));
}

// A truncated image (its header intact) is found by Open, without decoding, like a corrupt one.
TEST(KittiDataset, TruncatedImageIsAnErrorOrSkipped) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  const std::string path = root + "/sequences/05/image_0/000003.png";
  const std::string png = test::ReadText(path);
  WriteText(path, png.substr(0, png.size() - 20));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(KittiOptions(root)); },
                                  {path + ": truncated PNG (no IEND chunk at its end) (dataset frame 3)"}));
  DatasetOptions options = KittiOptions(root);
  options.skip_unreadable_frames = true;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d.frame(3).index, 4);
  EXPECT_TRUE(HasWarning(d.warnings(), {path + ": truncated PNG (no IEND chunk at its end) (dataset frame 3); frame skipped"}));
}

// Messages give the dataset's frame number, not the position in the selection.
TEST(KittiDataset, LoadImageErrorsNameTheDatasetFrameNumber) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  DatasetOptions options = KittiOptions(root);
  options.start = 1;
  options.stride = 2;
  const Dataset d = Dataset::Open(options);  // frames 1 and 3
  ASSERT_EQ(d.size(), 2u);
  std::filesystem::remove(root + "/sequences/05/image_0/000003.png");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { d.LoadImage(1); }, {"000003.png: missing image (dataset frame 3)"}));
}

TEST(KittiDataset, FewerPosesThanImagesSaysBothCounts) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  const std::string poses = test::ReadText(root + "/poses/05.txt");
  std::string three_lines;
  std::size_t at = 0;
  for (int k = 0; k < 3; ++k) {
    const std::size_t end = poses.find('\n', at) + 1;
    three_lines += poses.substr(at, end - at);
    at = end;
  }
  WriteText(root + "/poses/05.txt", three_lines);
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); },
                                      {"poses/05.txt: 3 poses for 5 frames", "times.txt"}));
  // More poses than frames: a warning, the extra poses are ignored.
  WriteText(root + "/poses/05.txt", poses + three_lines);
  const Dataset d = Dataset::Open(KittiOptions(root));
  EXPECT_TRUE(HasWarning(d.warnings(), {"poses/05.txt: 8 poses for 5 frames", "ignored"}));
}

TEST(KittiDataset, NonMonotonicTimesNameTheLine) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  WriteText(root + "/sequences/05/times.txt", "0\n0.1042283\n0.3\n0.2\n0.4\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); },
                                      {"times.txt:4: time 0.2 s is not after 0.3 s on line 3"}));
}

TEST(KittiDataset, FewerTimesThanFramesNeedsNoGuessing) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  // times.txt lists the frames: with 3 lines there are 3 frames, and the 2 other images are reported.
  WriteText(root + "/sequences/05/times.txt", "0\n0.1\n0.2\n");
  const Dataset d = Dataset::Open(KittiOptions(root));
  EXPECT_EQ(d.size(), 3u);
  EXPECT_TRUE(HasWarning(d.warnings(), {"holds 5 PNG images", "lists 3 frames"}));
  EXPECT_TRUE(HasWarning(d.warnings(), {"poses/05.txt: 5 poses for 3 frames"}));
}

TEST(KittiDataset, MissingTimesFallsBackToTheImagesAndTheDefaultInterval) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  std::filesystem::remove(root + "/sequences/05/times.txt");
  DatasetOptions options = KittiOptions(root);
  options.default_frame_interval_s = 0.25;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 5u);
  EXPECT_DOUBLE_EQ(d.frame(4).timestamp_s, 1.0);
  EXPECT_TRUE(HasWarning(d.warnings(), {"times.txt: missing", "5 frames counted from the images"}));
}

TEST(KittiDataset, MalformedPoseNumbersNameFileAndLine) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  const std::string good = "1 0 0 0 0 1 0 0 0 0 1 0\n";
  WriteText(root + "/poses/05.txt", good + "1 0 0 abc 0 1 0 0 0 0 1 0\n" + good + good + good);
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); },
                                      {"poses/05.txt:2: pose entry 'abc' (column 4) is not a number"}));
  WriteText(root + "/poses/05.txt", good + good + "1 0 0 nan 0 1 0 0 0 0 1 0\n" + good + good);
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); },
                                      {"poses/05.txt:3: pose entry is nan (column 4); a finite number is required"}));
  WriteText(root + "/poses/05.txt", good + "1 0 0 0 0 1 0 0 0 0 1\n" + good + good + good);
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); },
                                      {"poses/05.txt:2: expected 12 numbers", "found 11"}));
}

TEST(KittiDataset, CalibrationErrorsNameTheLine) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("kitti");
  WriteText(root + "/sequences/05/calib.txt", "P0: 1 0 2 0 0 1 3 0 0 0 1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); },
                                      {"calib.txt:1: P0: needs 12 numbers", "found 11"}));
  WriteText(root + "/sequences/05/calib.txt", "P1: 1 0 2 0 0 1 3 0 0 0 1 0\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(KittiOptions(root)); }, {"calib.txt: no line starting with 'P0:'"}));
  std::filesystem::remove(root + "/sequences/05/calib.txt");
  const Dataset d = Dataset::Open(KittiOptions(root));
  EXPECT_FALSE(d.intrinsics().has_value());
  EXPECT_TRUE(HasWarning(d.warnings(), {"calib.txt: missing"}));
}

TEST(KittiDataset, UserIntrinsicsReplaceCalibration) {
  DatasetOptions options = KittiOptions(FixturePath("kitti"));
  options.intrinsics = {500.0, 510.0, 16.0, 12.0};
  const Dataset d = Dataset::Open(options);
  ASSERT_TRUE(d.intrinsics().has_value());
  EXPECT_DOUBLE_EQ(d.intrinsics()->fx, 500.0);
  EXPECT_DOUBLE_EQ(d.intrinsics()->cy, 12.0);
}

TEST(KittiDataset, PosesFileOverride) {
  TempDir tmp;
  WriteText(tmp / "gt.txt", "1 0 0 9 0 1 0 0 0 0 1 0\n1 0 0 8 0 1 0 0 0 0 1 0\n1 0 0 7 0 1 0 0 0 0 1 0\n"
            "1 0 0 6 0 1 0 0 0 0 1 0\n1 0 0 5 0 1 0 0 0 0 1 0\n");
  DatasetOptions options = KittiOptions(FixturePath("kitti"));
  options.poses_file = tmp / "gt.txt";
  const Dataset d = Dataset::Open(options);
  EXPECT_DOUBLE_EQ(d.frame(1).position.x(), 8.0);
  options.poses_file = tmp / "missing.txt";
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(options); }, {"missing.txt: no such file"}));
}

TEST(KittiDataset, CheckListsEveryBadField) {
  DatasetOptions options;
  options.type = DatasetType::kKitti;
  options.sequence = "5a";
  options.stride = 0;
  options.default_frame_interval_s = -1.0;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { options.Check(); },
                                               {"root is empty", "sequence must be digits", "stride must be >= 1",
                                                "default_frame_interval_s must be > 0"}));
}

TEST(DatasetType, ParsesTheDocumentedNames) {
  EXPECT_EQ(ParseDatasetType("kitti"), DatasetType::kKitti);
  EXPECT_EQ(ParseDatasetType("newcollege"), DatasetType::kNewCollege);
  EXPECT_EQ(ParseDatasetType("StLucia"), DatasetType::kStLucia);
  EXPECT_EQ(ParseDatasetType("folder"), DatasetType::kFolder);
  EXPECT_EQ(ParseDatasetType("video"), DatasetType::kVideo);
  for (DatasetType t : {DatasetType::kKitti, DatasetType::kNewCollege, DatasetType::kStLucia, DatasetType::kFolder,
                        DatasetType::kVideo}) {
    EXPECT_EQ(ParseDatasetType(DatasetTypeName(t)), t);
  }
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { ParseDatasetType("euroc"); }, {"'euroc'", "kitti, newcollege"}));
}

}  // namespace
}  // namespace loopdetect
