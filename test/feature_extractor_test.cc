#include "loopdetect/features.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

const std::string kPhoto = test::DataPath("ukbench/ukbench00000.jpg");

TEST(FeatureExtractor, RealPhotoGivesUpToTheRequestedNumberOfFeaturesInsideTheImage) {
  FeatureExtractorOptions o;
  o.num_features = 500;
  const Features f = FeatureExtractor(o).ExtractFromFile(kPhoto);
  EXPECT_GT(f.size(), 300u);
  EXPECT_LE(f.size(), 500u);
  EXPECT_EQ(f.keypoints.size(), f.descriptors.size());
  EXPECT_EQ(f.image_width, 640);
  EXPECT_EQ(f.image_height, 480);
  for (const Keypoint& k : f.keypoints) {
    EXPECT_GE(k.x, 0.f);
    EXPECT_LT(k.x, 640.f);
    EXPECT_GE(k.y, 0.f);
    EXPECT_LT(k.y, 480.f);
    EXPECT_GE(k.octave, 0);
    EXPECT_LT(k.octave, o.num_levels);
  }
}

TEST(FeatureExtractor, ColourAndGreyVersionsOfAnImageGiveTheSameFeatures) {
  const cv::Mat colour = cv::imread(kPhoto, cv::IMREAD_COLOR);
  cv::Mat grey;
  cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  const FeatureExtractor extractor;
  const Features a = extractor.Extract(colour);
  const Features b = extractor.Extract(grey);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a.descriptors[i], b.descriptors[i]);
}

TEST(FeatureExtractor, SixteenBitImageIsScaledToEightBits) {
  const cv::Mat grey = cv::imread(kPhoto, cv::IMREAD_GRAYSCALE);
  cv::Mat wide;
  grey.convertTo(wide, CV_16U, 257.0);
  const FeatureExtractor extractor;
  EXPECT_EQ(extractor.Extract(wide).size(), extractor.Extract(grey).size());
}

TEST(FeatureExtractor, EmptyImageIsAnErrorAndBlankImageGivesNoFeatures) {
  const FeatureExtractor extractor;
  EXPECT_THROW(extractor.Extract(cv::Mat()), InvalidArgumentError);
  const Features blank = extractor.Extract(cv::Mat(200, 300, CV_8UC1, cv::Scalar(128)));
  EXPECT_TRUE(blank.empty());
  EXPECT_EQ(blank.image_width, 300);
  EXPECT_THROW(extractor.Extract(cv::Mat(10, 10, CV_32FC1, cv::Scalar(0))), InvalidArgumentError);
}

TEST(FeatureExtractor, MissingEmptyCorruptOrTruncatedFileNamesTheFileAndTheProblem) {
  test::TempDir dir;
  std::ofstream(dir.file("corrupt.png")) << "not a png";
  std::ofstream(dir.file("empty.png"));
  const std::string jpeg = test::ReadText(kPhoto);
  std::ofstream(dir.file("truncated.jpg"), std::ios::binary) << jpeg.substr(0, jpeg.size() / 2);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {dir.file("missing.png"), "missing image"},
      {dir.file("empty.png"), "empty image file"},
      {dir.file("corrupt.png"), "not a decodable image (unknown or corrupt header)"},
      {dir.file("truncated.jpg"), "truncated JPEG (no end-of-image marker at its end)"},
      {dir.path(), "not a regular file"},
  };
  for (const auto& [path, problem] : cases) {
    try {
      FeatureExtractor().ExtractFromFile(path);
      ADD_FAILURE() << "expected IoError for " << path;
    } catch (const IoError& e) {
      EXPECT_EQ(std::string(e.what()), path + ": " + problem);
    }
  }
}

TEST(FeatureExtractor, SixteenBitColourWithAlphaIsReadAndAnUnsupportedPixelTypeIsTheFilesFault) {
  test::TempDir dir;
  const cv::Mat grey = cv::imread(kPhoto, cv::IMREAD_GRAYSCALE);
  cv::Mat bgra, wide;
  cv::cvtColor(grey, bgra, cv::COLOR_GRAY2BGRA);
  bgra.convertTo(wide, CV_16U, 257.0);
  ASSERT_TRUE(cv::imwrite(dir.file("wide.png"), wide));
  const FeatureExtractor extractor;
  EXPECT_EQ(extractor.ExtractFromFile(dir.file("wide.png")).size(), extractor.Extract(grey).size());
  // 32-bit float pixels: a FormatError naming the file (exit 1 in the tool, not a usage error).
  ASSERT_TRUE(cv::imwrite(dir.file("float.tiff"), cv::Mat(64, 64, CV_32FC1, cv::Scalar(0.5))));
  try {
    extractor.ExtractFromFile(dir.file("float.tiff"));
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()), dir.file("float.tiff") + ": unsupported image type (OpenCV type 5): expected 8-bit or "
                                                              "16-bit grey, BGR or BGRA");
  }
}

TEST(FeatureExtractor, ClaheStillFindsFeaturesOnADarkImage) {
  cv::Mat dark = cv::imread(kPhoto, cv::IMREAD_GRAYSCALE) / 8;
  FeatureExtractorOptions o;
  o.clahe = true;
  EXPECT_GT(FeatureExtractor(o).Extract(dark).size(), FeatureExtractor().Extract(dark).size());
}

TEST(FeatureExtractor, InvalidOptionsAreAllListed) {
  FeatureExtractorOptions o;
  o.num_features = 0;
  o.scale_factor = 1.0;
  try {
    FeatureExtractor{o};
    FAIL();
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("num_features"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("scale_factor"), std::string::npos);
  }
}

}  // namespace
}  // namespace loopdetect
