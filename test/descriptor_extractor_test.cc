// The DescriptorSet extractors: each OpenCV type on a real photo gives rows of its documented
// kind and width; the ONNX decoding on tiny hand-made networks (test/data/onnx, written by
// tools/make_test_onnx.py) finds the hand-computed keypoints and descriptors.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "loopdetect/descriptor_set.h"
#include "loopdetect/errors.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

const std::string kPhoto = "ukbench56/ukbench00000.jpg";  // 320 x 240

struct Expected {
  FeatureType type;
  DescriptorKind kind;
  int width;
  bool binary;
};

TEST(DescriptorExtractor, EachTypeOnARealPhotoGivesRowsOfItsDocumentedKindAndWidth) {
  for (const Expected& e : {Expected{FeatureType::kOrb, DescriptorKind::kOrb, 256, true}, Expected{FeatureType::kBrisk, DescriptorKind::kBrisk, 512, true},
                            Expected{FeatureType::kAkaze, DescriptorKind::kAkaze, 486, true}, Expected{FeatureType::kSift, DescriptorKind::kSift, 128, false}}) {
    for (bool clahe : {false, true}) {
      DescriptorExtractorOptions o;
      o.type = e.type;
      o.num_features = 300;
      o.clahe = clahe;
      const DescriptorSet s = DescriptorExtractor(o).ExtractFromFile(test::DataPath(kPhoto));
      SCOPED_TRACE(ToString(e.type) + (clahe ? " clahe" : ""));
      EXPECT_EQ(s.kind, e.kind);
      EXPECT_EQ(s.width, e.width);
      EXPECT_EQ(s.binary(), e.binary);
      EXPECT_EQ(s.image_width, 320);
      EXPECT_EQ(s.image_height, 240);
      EXPECT_GT(s.size(), 50u);  // a textured photo
      EXPECT_LE(s.size(), 300u);
      if (e.binary) {
        EXPECT_EQ(s.row_bytes(), (e.width + 7) / 8);
        EXPECT_EQ(s.bytes.size(), s.size() * static_cast<std::size_t>(s.row_bytes()));
        EXPECT_TRUE(s.floats.empty());
      } else {
        EXPECT_EQ(s.floats.size(), s.size() * 128u);
        EXPECT_TRUE(s.bytes.empty());
      }
      if (e.kind == DescriptorKind::kAkaze) {  // 486 bits in 61 bytes: the last 2 bits unused
        for (std::size_t i = 0; i < s.size(); ++i) EXPECT_EQ(s.binary_row(i)[60] & 0xC0, 0) << i;
      }
      for (const Keypoint& k : s.keypoints) {
        EXPECT_GE(k.x, 0.f);
        EXPECT_LT(k.x, 320.f);
        EXPECT_GE(k.y, 0.f);
        EXPECT_LT(k.y, 240.f);
      }
    }
  }
}

TEST(DescriptorExtractor, HistogramEqualisationChangesWhatADarkImageGives) {
  cv::Mat dark = cv::imread(test::DataPath(kPhoto), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(dark.empty());
  dark.convertTo(dark, CV_8U, 0.15);  // grey levels 0..38: few corners above BRISK's threshold
  DescriptorExtractorOptions o;
  o.type = FeatureType::kBrisk;
  const std::size_t plain = DescriptorExtractor(o).Extract(dark).size();
  o.equalize_histogram = true;
  const std::size_t equalised = DescriptorExtractor(o).Extract(dark).size();
  EXPECT_GT(equalised, 2 * plain + 20) << plain << " vs " << equalised;
}

TEST(DescriptorExtractor, OptionsCheckListsEveryBadField) {
  DescriptorExtractorOptions o;
  o.type = FeatureType::kOnnx;
  o.num_features = 0;
  o.onnx_input_width = 12;
  o.detection_threshold = 1.5;
  try {
    o.Check();
    FAIL();
  } catch (const InvalidArgumentError& e) {
    const std::string m = e.what();
    for (const char* field : {"num_features", "model", "onnx_input_width", "detection_threshold"}) EXPECT_NE(m.find(field), std::string::npos) << m;
  }
  EXPECT_THROW(ParseFeatureType("surf"), InvalidArgumentError);
  EXPECT_EQ(ParseFeatureType("SIFT"), FeatureType::kSift);
}

// The image of the ONNX tests: 16 x 16 black, pixel (x 5, y 2) = 255 in cell (0, 0) and pixel
// (x 9, y 14) = 204 (0.8) in cell (1, 1).
cv::Mat TwoPeaks() {
  cv::Mat image(16, 16, CV_8UC1, cv::Scalar(0));
  image.at<std::uint8_t>(2, 5) = 255;
  image.at<std::uint8_t>(14, 9) = 204;
  return image;
}

DescriptorSet RunTinyNet(const std::string& file, OnnxLayout layout, int num_features) {
  DescriptorExtractorOptions o;
  o.type = FeatureType::kOnnx;
  o.model = test::DataPath("onnx/" + file);
  o.onnx_layout = layout;
  o.onnx_input_width = 16;
  o.onnx_input_height = 16;
  o.num_features = num_features;
  return DescriptorExtractor(o).Extract(TwoPeaks());
}

// Hand computation (see tools/make_test_onnx.py): a bright pixel of value v has logit 10 v, the
// other 63 pixels and the dustbin 0, so heat = e^(10v) / (e^(10v) + 64); a cell without one has
// heat 1/65 < 0.05 everywhere. Descriptor channels per cell: 0 = cell mean, 1 = 1, 2 = pixel
// (2, 5) of the cell; sampled at ((x + 0.5) / 8 - 0.5, (y + 0.5) / 8 - 0.5), clamped to [0, 1]:
//  keypoint (5, 2):  u = 0.1875, v = 0 -> ch0 = 0.8125 / 64, ch1 = 1, ch2 = 0.8125
//  keypoint (9, 14): u = 0.6875, v = 1 -> ch0 = 0.6875 * 0.8 / 64, ch1 = 1, ch2 = 0
void ExpectHandComputed(const DescriptorSet& s, int dim, double reliability) {
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.kind, DescriptorKind::kLearned);
  EXPECT_EQ(s.width, dim);
  EXPECT_FLOAT_EQ(s.keypoints[0].x, 5.f);
  EXPECT_FLOAT_EQ(s.keypoints[0].y, 2.f);
  EXPECT_FLOAT_EQ(s.keypoints[1].x, 9.f);
  EXPECT_FLOAT_EQ(s.keypoints[1].y, 14.f);
  const double h0 = std::exp(10.0) / (std::exp(10.0) + 64.0), h1 = std::exp(8.0) / (std::exp(8.0) + 64.0);
  EXPECT_NEAR(s.keypoints[0].response, h0 * reliability, 1e-4);
  EXPECT_NEAR(s.keypoints[1].response, h1 * reliability, 1e-4);
  const double d0[3] = {0.8125 / 64.0, 1.0, 0.8125}, d1[3] = {0.6875 * 0.8 / 64.0, 1.0, 0.0};
  for (int k = 0; k < 2; ++k) {
    const double* d = k == 0 ? d0 : d1;
    const double norm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const float* row = s.float_row(static_cast<std::size_t>(k));
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(row[c], d[c] / norm, 1e-5) << "keypoint " << k << " channel " << c;
    for (int c = 3; c < dim; ++c) EXPECT_EQ(row[c], 0.f) << c;
  }
}

TEST(DescriptorExtractor, DecodesTheXFeatLayoutOfATinyNetwork) {
  ExpectHandComputed(RunTinyNet("tiny_xfeat.onnx", OnnxLayout::kAuto, 100), 64, 0.5);  // score = heat x reliability 0.5
  ExpectHandComputed(RunTinyNet("tiny_xfeat.onnx", OnnxLayout::kXFeat, 100), 64, 0.5);
  const DescriptorSet top1 = RunTinyNet("tiny_xfeat.onnx", OnnxLayout::kAuto, 1);
  ASSERT_EQ(top1.size(), 1u);  // the stronger (255) peak
  EXPECT_FLOAT_EQ(top1.keypoints[0].x, 5.f);
}

TEST(DescriptorExtractor, DecodesTheSuperPointLayoutOfATinyNetwork) {
  ExpectHandComputed(RunTinyNet("tiny_superpoint.onnx", OnnxLayout::kAuto, 100), 256, 1.0);  // score = heat
  // XFeat's layout asked of a net without a reliability map: a clear error.
  EXPECT_THROW(RunTinyNet("tiny_superpoint.onnx", OnnxLayout::kXFeat, 100), FormatError);
}

TEST(DescriptorExtractor, KeypointsMapBackToTheOriginalPixelsWhenTheImageIsResized) {
  cv::Mat big;
  cv::resize(TwoPeaks(), big, cv::Size(32, 32), 0, 0, cv::INTER_NEAREST);  // each pixel 2 x 2
  DescriptorExtractorOptions o;
  o.type = FeatureType::kOnnx;
  o.model = test::DataPath("onnx/tiny_xfeat.onnx");
  o.onnx_input_width = 16;
  o.onnx_input_height = 16;
  const DescriptorSet s = DescriptorExtractor(o).Extract(big);  // INTER_AREA back to TwoPeaks()
  ASSERT_EQ(s.size(), 2u);
  EXPECT_FLOAT_EQ(s.keypoints[0].x, 10.5f);  // (5 + 0.5) * 2 - 0.5
  EXPECT_FLOAT_EQ(s.keypoints[0].y, 4.5f);
  EXPECT_EQ(s.image_width, 32);
}

TEST(DescriptorExtractor, MissingModelIsAnIoErrorNamingTheFile) {
  DescriptorExtractorOptions o;
  o.type = FeatureType::kOnnx;
  o.model = "/nonexistent/net.onnx";
  try {
    DescriptorExtractor e(o);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/net.onnx"), std::string::npos);
  }
}

TEST(DecodeFeatureMaps, NmsKeepsTheLocalMaximumAndDropsItsWeakerNeighbour) {
  // One cell (8 x 8 pixels): logits 6 at pixel (1, 1), 5 at (2, 2) (inside its 5 x 5 window), 5
  // at (6, 6) (outside it); everything else 0.
  std::vector<float> logits(65, 0.f);
  logits[1 * 8 + 1] = 6.f;
  logits[2 * 8 + 2] = 5.f;
  logits[6 * 8 + 6] = 5.f;
  const std::vector<float> desc = {3.f, 4.f};  // d = 2, one cell: every keypoint gets (0.6, 0.8)
  const DescriptorSet s = DecodeFeatureMaps(logits, desc, 2, {}, 1, 1, 10, 2, 0.05);
  ASSERT_EQ(s.size(), 2u);
  const double z = std::exp(6.0) + 2 * std::exp(5.0) + 62.0;
  EXPECT_FLOAT_EQ(s.keypoints[0].x, 1.f);
  EXPECT_NEAR(s.keypoints[0].response, std::exp(6.0) / z, 1e-6);
  EXPECT_FLOAT_EQ(s.keypoints[1].x, 6.f);
  EXPECT_NEAR(s.keypoints[1].response, std::exp(5.0) / z, 1e-6);
  EXPECT_NEAR(s.float_row(1)[0], 0.6, 1e-6);
  EXPECT_NEAR(s.float_row(1)[1], 0.8, 1e-6);
}

}  // namespace
}  // namespace loopdetect
