#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "loopdetect/dataset.h"
#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/video_source.h"
#include "loopdetect/errors.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::FixturePath;
using test::HasWarning;
using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

DatasetOptions FolderOptions(const std::string& root) { return test::ReaderOptions(DatasetType::kFolder, root); }

std::string Name(const Frame& f) { return std::filesystem::path(f.image_path).filename().string(); }

TEST(FolderDataset, NaturalNameOrderAndDefaultInterval) {
  const Dataset d = Dataset::Open(FolderOptions(FixturePath("folder/plain")));
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(Name(d.frame(0)), "img_1.png");
  EXPECT_EQ(Name(d.frame(1)), "img_2.png");
  EXPECT_EQ(Name(d.frame(2)), "img_10.png");  // not between img_1 and img_2
  EXPECT_DOUBLE_EQ(d.frame(2).timestamp_s, 0.2);
  EXPECT_FALSE(d.has_positions());
  EXPECT_FALSE(d.intrinsics().has_value());
  EXPECT_EQ(d.LoadImage(2).at<unsigned char>(12, 16), 30);
}

TEST(FolderDataset, NaturalLessOrdersNumbersByValue) {
  using internal::NaturalLess;
  EXPECT_TRUE(NaturalLess("img2", "img10"));
  EXPECT_FALSE(NaturalLess("img10", "img2"));
  EXPECT_TRUE(NaturalLess("a9b", "a10a"));
  EXPECT_TRUE(NaturalLess("frame_0002", "frame_10"));
  EXPECT_FALSE(NaturalLess("same", "same"));
  // Equal values, different spellings: still a strict order.
  EXPECT_NE(NaturalLess("x01", "x1"), NaturalLess("x1", "x01"));
}

TEST(FolderDataset, TimesFileAndKittiPosesByOrder) {
  DatasetOptions options = FolderOptions(FixturePath("folder/plain"));
  options.times_file = FixturePath("folder/plain/times.txt");
  options.poses_file = FixturePath("folder/plain/poses_kitti.txt");
  const Dataset d = Dataset::Open(options);
  EXPECT_DOUBLE_EQ(d.frame(1).timestamp_s, 0.5);
  ASSERT_TRUE(d.frame(2).has_position);
  EXPECT_DOUBLE_EQ(d.frame(2).position.x(), 2.0);  // third line, third image (img_10)
  EXPECT_TRUE(d.warnings().empty());
}

TEST(FolderDataset, CsvPositionsByTimeOrByOrder) {
  DatasetOptions options = FolderOptions(FixturePath("folder/plain"));
  options.times_file = FixturePath("folder/plain/times.txt");
  options.poses_file = FixturePath("folder/plain/positions.csv");  // "time,x,y,z" header
  options.pose_format = PoseFormat::kCsv;
  Dataset d = Dataset::Open(options);
  EXPECT_DOUBLE_EQ(d.frame(1).position.x(), 10.0);
  EXPECT_DOUBLE_EQ(d.frame(1).position.y(), 5.0);
  options.csv_columns.time_column = -1;  // rows by order
  options.times_file.clear();
  d = Dataset::Open(options);
  EXPECT_DOUBLE_EQ(d.frame(2).position.x(), 20.0);
}

TEST(FolderDataset, TumTrajectoryByTimestampFromFileNames) {
  DatasetOptions options = FolderOptions(FixturePath("folder/tum"));
  options.timestamps_from_filenames = true;
  options.poses_file = FixturePath("folder/tum/groundtruth.txt");
  options.pose_format = PoseFormat::kTum;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_DOUBLE_EQ(d.frame(0).timestamp_s, 1305031102.175304);
  // Interpolated between the 10 ms samples: x = 10 * (t - 1305031102).
  ASSERT_TRUE(d.frame(0).has_position);
  EXPECT_NEAR(d.frame(0).position.x(), 1.75304, 1e-5);
  EXPECT_NEAR(d.frame(2).position.x(), 2.43211, 1e-5);
  EXPECT_DOUBLE_EQ(d.frame(2).position.y(), 1.0);
  EXPECT_DOUBLE_EQ(d.frame(2).position.z(), 2.0);
  EXPECT_TRUE(d.warnings().empty());

  // Beyond the tolerance a frame keeps no position, and a warning counts them.
  options.pose_time_tolerance_s = 0.001;
  const Dataset strict = Dataset::Open(options);
  EXPECT_FALSE(strict.has_positions());
  EXPECT_TRUE(HasWarning(strict.warnings(), {"groundtruth.txt: 3 of 3 frames have no pose within 0.001 s"}));
  // Nearest sample within tolerance when only one side is close.
  options.pose_time_tolerance_s = 0.005;
  const Dataset nearest = Dataset::Open(options);
  EXPECT_DOUBLE_EQ(nearest.frame(0).position.x(), 1.8);  // .175304: .18 is 4.7 ms away, .17 is 5.3 ms
}

TEST(FolderDataset, TumNeedsImageTimes) {
  DatasetOptions options = FolderOptions(FixturePath("folder/tum"));
  options.poses_file = FixturePath("folder/tum/groundtruth.txt");
  options.pose_format = PoseFormat::kTum;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); },
                                               {"tum poses are matched to images by timestamp",
                                                "times_file or timestamps_from_filenames"}));
  options.timestamps_from_filenames = true;
  options.times_file = "t.txt";
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { options.Check(); }, {"choose one"}));
}

TEST(FolderDataset, FileNamesThatAreNotTimes) {
  DatasetOptions options = FolderOptions(FixturePath("folder/plain"));
  options.timestamps_from_filenames = true;
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); },
                                      {"img_", ".png: file name 'img_", "is not a time in seconds"}));
}

TEST(FolderDataset, PoseAndTimeCountErrors) {
  TempDir tmp;
  WriteText(tmp / "two.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n");
  DatasetOptions options = FolderOptions(FixturePath("folder/plain"));
  options.poses_file = tmp / "two.txt";
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {"two.txt: 2 poses for 3 frames (images in"}));
  WriteText(tmp / "times.txt", "0\n1\n");
  options.poses_file.clear();
  options.times_file = tmp / "times.txt";
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); }, {"times.txt: 2 times for 3 frames"}));
  WriteText(tmp / "times.txt", "0\n# comment\n1\n1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Dataset::Open(options); },
                                      {"times.txt:4: time 1 s is not after 1 s on line 3"}));
}

TEST(FolderDataset, EmptyOrMissingFolder) {
  TempDir tmp;
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(FolderOptions(tmp.path())); },
                                  {tmp.path() + ": no images with extension .png .jpg"}));
  DatasetOptions options = FolderOptions(FixturePath("folder/plain"));
  options.image_extensions = {".JPG"};
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(options); }, {"no images with extension .JPG"}));
  options.image_extensions = {"png"};
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { Dataset::Open(options); }, {"\"png\" must start with a dot"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(FolderOptions(tmp / "absent")); },
                                  {"absent: no such folder (image folder)"}));
}

TEST(FolderDataset, UnreadableImagesSkippedWithWarnings) {
  TempDir tmp;
  const std::string root = tmp.CopyFixture("folder/plain");
  WriteText(root + "/img_2.png", "");
  WriteText(root + "/img_3.png", "garbage");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(FolderOptions(root)); }, {"img_2.png: empty image file"}));
  DatasetOptions options = FolderOptions(root);
  options.skip_unreadable_frames = true;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(Name(d.frame(1)), "img_10.png");
  EXPECT_TRUE(HasWarning(d.warnings(), {"img_3.png: not a decodable image", "skipped"}));
}

// OpenCV decodes a truncated JPEG without an error (the missing rows grey) and only logs a
// warning: Open finds it by its missing end-of-image marker.
TEST(FolderDataset, TruncatedJpegIsFoundWhenOpened) {
  TempDir tmp;
  cv::Mat image(120, 160, CV_8UC1);
  cv::randu(image, 0, 255);
  ASSERT_TRUE(cv::imwrite(tmp / "a.jpg", image));
  ASSERT_TRUE(cv::imwrite(tmp / "b.jpg", image));
  const std::string jpeg = test::ReadText(tmp / "b.jpg");
  ASSERT_EQ(jpeg.substr(jpeg.size() - 2), "\xFF\xD9");
  WriteText(tmp / "b.jpg", jpeg.substr(0, jpeg.size() / 2));
  ASSERT_FALSE(cv::imread(tmp / "b.jpg").empty());  // what the check is for
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(FolderOptions(tmp.path())); },
                                  {tmp / "b.jpg: truncated JPEG (no end-of-image marker at its end) (dataset frame 1)"}));
  // Bytes after the marker (some writers pad files) are no truncation.
  WriteText(tmp / "b.jpg", jpeg + std::string(100, '\0'));
  EXPECT_EQ(Dataset::Open(FolderOptions(tmp.path())).LoadImage(1).cols, 160);
  // More than a KiB after it (a motion photo's video): the file's segments reach the end marker.
  std::string video(5000, '\x55');
  video[100] = '\xFF';
  WriteText(tmp / "b.jpg", jpeg + video);
  EXPECT_EQ(Dataset::Open(FolderOptions(tmp.path())).LoadImage(1).cols, 160);
  // Cut inside the scan data, with the same bytes appended: still truncated.
  WriteText(tmp / "b.jpg", jpeg.substr(0, jpeg.size() / 2) + video);
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(FolderOptions(tmp.path())); },
                                  {tmp / "b.jpg: truncated JPEG (no end-of-image marker at its end) (dataset frame 1)"}));
}

TEST(FolderDataset, APngWithDataAfterItsEndIsNoTruncation) {
  TempDir tmp;
  cv::Mat image(120, 160, CV_8UC1);
  cv::randu(image, 0, 255);
  ASSERT_TRUE(cv::imwrite(tmp / "a.png", image));
  const std::string png = test::ReadText(tmp / "a.png");
  WriteText(tmp / "a.png", png + std::string(3000, 'x'));
  EXPECT_EQ(Dataset::Open(FolderOptions(tmp.path())).LoadImage(0).cols, 160);
  WriteText(tmp / "a.png", png.substr(0, png.size() / 2) + std::string(3000, 'x'));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(FolderOptions(tmp.path())); },
                                  {tmp / "a.png: truncated PNG (no IEND chunk at its end) (dataset frame 0)"}));
}

TEST(FolderDataset, ColourImagesAsStoredOrGrey) {
  TempDir tmp;
  cv::Mat colour(24, 32, CV_8UC3, cv::Scalar(255, 0, 0));  // blue
  ASSERT_TRUE(cv::imwrite(tmp / "a.png", colour));
  DatasetOptions options = FolderOptions(tmp.path());
  EXPECT_EQ(Dataset::Open(options).LoadImage(0).type(), CV_8UC1);
  options.grayscale = false;
  const cv::Mat stored = Dataset::Open(options).LoadImage(0);
  ASSERT_EQ(stored.type(), CV_8UC3);
  EXPECT_EQ(stored.at<cv::Vec3b>(0, 0)[0], 255);
}

// ---- video ---------------------------------------------------------------------------------

int Grey(const cv::Mat& image) { return image.at<unsigned char>(12, 16); }

DatasetOptions VideoOptions(const std::string& path) { return test::ReaderOptions(DatasetType::kVideo, path); }

TEST(VideoDataset, FramesTimesAndSequentialDecoding) {
  TempDir tmp;
  const std::string video = tmp / "clip.avi";
  if (!test::WriteTestVideo(video, 12, 10.0)) GTEST_SKIP() << "no MJPG video writer in this OpenCV build";
  const Dataset d = Dataset::Open(VideoOptions(video));
  ASSERT_EQ(d.size(), 12u);
  EXPECT_NEAR(d.frame(7).timestamp_s, 0.7, 1e-6);
  EXPECT_EQ(d.frame(7).image_path, video + "#7");
  EXPECT_FALSE(d.has_positions());
  for (std::size_t k = 0; k < d.size(); ++k) {
    const cv::Mat image = d.LoadImage(k);
    ASSERT_EQ(image.type(), CV_8UC1);
    EXPECT_NEAR(Grey(image), 10 * static_cast<int>(k + 1), 3) << "frame " << k;
  }
  EXPECT_NEAR(Grey(d.LoadImage(3)), 40, 3);  // backwards
  EXPECT_NEAR(Grey(d.LoadImage(9)), 100, 3);
  const Dataset copy = d;  // copies share the capture
  EXPECT_NEAR(Grey(copy.LoadImage(10)), 110, 3);
}

TEST(VideoDataset, StrideKeepsFrameNumbers) {
  TempDir tmp;
  const std::string video = tmp / "clip.avi";
  if (!test::WriteTestVideo(video, 12, 10.0)) GTEST_SKIP() << "no MJPG video writer in this OpenCV build";
  DatasetOptions options = VideoOptions(video);
  options.start = 1;
  options.stride = 3;
  const Dataset d = Dataset::Open(options);
  ASSERT_EQ(d.size(), 4u);  // 1, 4, 7, 10
  EXPECT_EQ(d.frame(3).index, 10);
  EXPECT_NEAR(Grey(d.LoadImage(1)), 50, 3);
  EXPECT_NEAR(Grey(d.LoadImage(3)), 110, 3);
}

TEST(VideoDataset, SequentialReadsDoNotSeek) {
  TempDir tmp;
  const std::string video = tmp / "clip.avi";
  if (!test::WriteTestVideo(video, 12, 10.0)) GTEST_SKIP() << "no MJPG video writer in this OpenCV build";
  internal::VideoSource source(video, true);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(Grey(source.Read(k)), 10 * (k + 1), 3);
  for (int k = 7; k < 12; k += 2) EXPECT_NEAR(Grey(source.Read(k)), 10 * (k + 1), 3);  // short skips grab forward
  EXPECT_EQ(source.num_seeks(), 0);
  EXPECT_NEAR(Grey(source.Read(2)), 30, 3);
  EXPECT_EQ(source.num_seeks(), 1);
  EXPECT_TRUE(ThrowsWith<IoError>([&] { source.Read(12); }, {"clip.avi: frame 12"}));
}

TEST(VideoDataset, MissingOrUndecodableVideo) {
  TempDir tmp;
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(VideoOptions(tmp / "none.avi")); },
                                  {"none.avi: no such file (video)"}));
  WriteText(tmp / "text.avi", "not a video at all");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { Dataset::Open(VideoOptions(tmp / "text.avi")); }, {"text.avi: cannot open video"}));
}

}  // namespace
}  // namespace loopdetect
