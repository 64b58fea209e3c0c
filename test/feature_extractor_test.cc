#include "loopdetect/features.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "test/test_util.h"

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

TEST(FeatureExtractor, MissingOrCorruptFileNamesTheFile) {
  test::TempDir dir;
  const std::string corrupt = dir.file("corrupt.png");
  { std::ofstream(corrupt) << "not a png"; }
  for (const std::string& path : {dir.file("missing.png"), corrupt}) {
    try {
      FeatureExtractor().ExtractFromFile(path);
      FAIL() << "expected IoError for " << path;
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    }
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
