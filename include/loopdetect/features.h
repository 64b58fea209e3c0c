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

// What a descriptor row is. Binary kinds compare by Hamming distance, float kinds by L2.
enum class DescriptorKind : std::uint32_t {
  kOrb = 0,      // 256 bits (32 bytes)
  kBrisk = 1,    // 512 bits (64 bytes)
  kAkaze = 2,    // MLDB, 486 bits stored in 61 bytes (the last 2 bits of byte 60 are zero)
  kSift = 3,     // 128 floats
  kLearned = 4,  // N floats, L2-normalised (the network's descriptor dimension)
};

bool IsBinary(DescriptorKind kind);
std::string ToString(DescriptorKind kind);  // "orb", "brisk", "akaze", "sift", "learned"
// "brisk (512-bit binary)", "sift (128 float)": the kind with its width, for messages.
std::string DescribeKind(DescriptorKind kind, int width);

// Keypoints and descriptors of one image; keypoints[i] is described by row i. ORB rows are
// `descriptors` (the fixed-size 256-bit fast path); any other kind (BRISK, AKAZE, SIFT, learned)
// is stored flat in `binary` (ceil(width / 8) bytes a row) or `floats` (width a row), with
// `descriptors` empty. The detector and verification take either; each index takes what its
// method can (the vocabulary tree every kind, HashBoW and HBST 256-bit ORB only).
struct Features {
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor256> descriptors;
  DescriptorKind kind = DescriptorKind::kOrb;
  int width = 256;  // bits per row (binary kinds) or floats per row (float kinds)
  std::vector<std::uint8_t> binary;
  std::vector<float> floats;
  int image_width = 0;   // pixels
  int image_height = 0;  // pixels

  bool orb() const { return kind == DescriptorKind::kOrb; }
  int row_bytes() const { return (width + 7) / 8; }
  std::size_t size() const {
    if (orb()) return descriptors.size();
    if (width <= 0) return 0;
    return IsBinary(kind) ? binary.size() / static_cast<std::size_t>(row_bytes()) : floats.size() / static_cast<std::size_t>(width);
  }
  bool empty() const { return size() == 0; }
  const std::uint8_t* binary_row(std::size_t i) const { return binary.data() + i * static_cast<std::size_t>(row_bytes()); }
  const float* float_row(std::size_t i) const { return floats.data() + i * static_cast<std::size_t>(width); }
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
