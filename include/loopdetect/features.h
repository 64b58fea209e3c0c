// ORB feature extraction. cv::Mat appears only as the input image; results are our own types.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "loopdetect/descriptor.h"

namespace loopdetect {

struct Keypoint {
  float x = 0.f;         // column of the keypoint centre, pixels of the input image
  float y = 0.f;         // row of the keypoint centre, pixels of the input image
  float size = 0.f;      // diameter of the described patch, pixels
  float angle = 0.f;     // orientation, degrees in [0, 360)
  float response = 0.f;  // detector response (Harris or FAST score)
  int octave = 0;        // pyramid level the keypoint was detected at (0 = full size)
};

// Keypoints and descriptors of one image; keypoints[i] is described by descriptors[i].
struct Features {
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor256> descriptors;
  int image_width = 0;   // pixels
  int image_height = 0;  // pixels

  std::size_t size() const { return descriptors.size(); }
  bool empty() const { return descriptors.empty(); }
};

enum class OrbScore { kHarris, kFast };

struct FeatureExtractorOptions {
  // Maximum number of keypoints kept per image (strongest first).
  int num_features = 1000;
  // Pyramid decimation ratio between levels (> 1). 1.2 is ORB's default; larger loses scale
  // invariance, smaller needs more levels to cover the same scale range.
  double scale_factor = 1.2;
  // Number of pyramid levels (>= 1).
  int num_levels = 8;
  // FAST corner threshold, grey levels (1..254). Lower finds more corners in low-contrast images.
  int fast_threshold = 20;
  // Border in pixels where no keypoint is detected; should be >= patch_size.
  int edge_threshold = 31;
  // Side of the descriptor patch, pixels.
  int patch_size = 31;
  OrbScore score = OrbScore::kHarris;
  // Equalise contrast with CLAHE before detection (helps under illumination change, costs ~1 ms
  // per 1241x376 frame).
  bool clahe = false;
  // CLAHE clip limit (contrast amplification cap) and tile grid size (tiles per side).
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;

  // Throws InvalidArgumentError listing every out-of-range field.
  void Check() const;
};

class FeatureExtractor {
 public:
  explicit FeatureExtractor(const FeatureExtractorOptions& options = {});
  ~FeatureExtractor();
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;

  // Grey (CV_8UC1), colour (CV_8UC3 BGR / CV_8UC4 BGRA) or 16-bit grey (scaled to 8 bits) image
  // of any size. Throws InvalidArgumentError for an empty image or another pixel type. An image
  // without corners gives empty Features, not an error. Not thread-safe: use one extractor per
  // thread.
  Features Extract(const cv::Mat& image) const;

  // Reads the image file and extracts; IoError "<file>: <problem>" when it is missing, empty,
  // truncated or cannot be decoded (see Dataset::LoadImage), FormatError naming the file for an
  // unsupported pixel type.
  Features ExtractFromFile(const std::string& path) const;

  const FeatureExtractorOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace loopdetect
