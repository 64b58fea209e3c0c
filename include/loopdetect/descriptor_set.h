// Descriptors of any kind (binary of any width, float of any dimension) for the non-ORB feature
// path: BRISK, AKAZE, SIFT and learned (ONNX) features. ORB keeps its own Descriptor256 fast path
// (features.h); this header is what the retrieval benchmark uses for the other types.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "loopdetect/features.h"

namespace loopdetect {

// Rows x width descriptors stored flat, plus the keypoint of each row.
struct DescriptorSet {
  DescriptorKind kind = DescriptorKind::kOrb;
  // Bits per row for a binary kind, floats per row for a float kind.
  int width = 256;
  std::vector<std::uint8_t> bytes;  // binary: rows x row_bytes(), row-major
  std::vector<float> floats;        // float: rows x width, row-major
  std::vector<Keypoint> keypoints;  // keypoints[i] is described by row i
  int image_width = 0;   // pixels of the input image
  int image_height = 0;  // pixels of the input image

  bool binary() const { return IsBinary(kind); }
  // Bytes of one binary row: ceil(width / 8).
  int row_bytes() const { return (width + 7) / 8; }
  std::size_t size() const { return keypoints.size(); }
  bool empty() const { return keypoints.empty(); }
  const std::uint8_t* binary_row(std::size_t i) const { return bytes.data() + i * static_cast<std::size_t>(row_bytes()); }
  const float* float_row(std::size_t i) const { return floats.data() + i * static_cast<std::size_t>(width); }
};

// The detector's Features of a set and back: ORB rows become Descriptor256 values, other kinds
// keep their flat rows. ToFeatures throws InvalidArgumentError when the rows and keypoints differ
// in number or an ORB set is not 256 bits wide.
Features ToFeatures(DescriptorSet set);
DescriptorSet ToDescriptorSet(const Features& features);

enum class FeatureType { kOrb, kBrisk, kAkaze, kSift, kOnnx };
std::string ToString(FeatureType type);  // "orb", "brisk", "akaze", "sift", "onnx"
// Parses the names above (case-insensitive); InvalidArgumentError listing them.
FeatureType ParseFeatureType(const std::string& name);
// The descriptor kind a feature type extracts (onnx: kLearned).
DescriptorKind KindOf(FeatureType type);

// Output layout of an ONNX feature network.
enum class OnnxLayout {
  kAuto,        // from the outputs: a 1-channel output means XFeat, otherwise SuperPoint
  kXFeat,       // feats 1xDxH/8xW/8, keypoints 1x65xH/8xW/8 logits, heatmap 1x1xH/8xW/8 reliability
  kSuperPoint,  // 1x65xH/8xW/8 logits and 1xDxH/8xW/8 coarse descriptors (D = 256 for SuperPoint)
};
std::string ToString(OnnxLayout layout);  // "auto", "xfeat", "superpoint"
OnnxLayout ParseOnnxLayout(const std::string& name);

struct DescriptorExtractorOptions {
  FeatureType type = FeatureType::kBrisk;
  // Maximum number of keypoints kept per image (strongest response first).
  int num_features = 1000;
  // Contrast equalisation before detection, for every type: CLAHE (clip limit, tiles per side)
  // or, when clahe is off, global histogram equalisation.
  bool clahe = false;
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;
  bool equalize_histogram = false;
  // ORB (type orb): the options of the Descriptor256 extractor (num_features and clahe above
  // override its own).
  FeatureExtractorOptions orb;
  // ONNX (type onnx): the model file, its output layout, and its input size in pixels (the
  // image is resized to it and keypoints mapped back; 0 x 0 = the image size rounded down to
  // multiples of 32, for networks that take any size).
  std::string model;
  OnnxLayout onnx_layout = OnnxLayout::kAuto;
  int onnx_input_width = 0;
  int onnx_input_height = 0;
  // ONNX: keypoint candidates are local maxima of the full-size heat map in a
  // (2 nms_radius + 1)^2 window with heat > detection_threshold (probability, 0..1).
  int nms_radius = 2;
  double detection_threshold = 0.05;

  // InvalidArgumentError listing every bad field.
  void Check() const;
};

class DescriptorExtractor {
 public:
  // Loads the ONNX model for type onnx (IoError naming a missing file, FormatError naming a file
  // OpenCV cannot read).
  explicit DescriptorExtractor(const DescriptorExtractorOptions& options);
  ~DescriptorExtractor();
  DescriptorExtractor(DescriptorExtractor&&) noexcept;
  DescriptorExtractor& operator=(DescriptorExtractor&&) noexcept;

  // The descriptor kind this extractor produces (onnx: kLearned; its width, the network's
  // descriptor channels, is known from the first image's DescriptorSet).
  DescriptorKind kind() const;

  // Grey, BGR, BGRA or 16-bit image; InvalidArgumentError for an empty one. Not thread-safe:
  // one extractor per thread.
  DescriptorSet Extract(const cv::Mat& image) const;
  // IoError naming an unreadable file.
  DescriptorSet ExtractFromFile(const std::string& path) const;

  const DescriptorExtractorOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Decoding of an ONNX feature network's outputs, separate from the network so that it can be
// tested on hand-made maps. `logits`: 65 x hc x wc (channel r*8+c is pixel (r, c) of a cell, 64 =
// dustbin); `descriptors`: d x hc x wc; `reliability`: hc x wc or empty (SuperPoint: score = heat).
// Keypoints in network-input pixels, top `num_features` by score; descriptors bilinearly sampled
// at ((x + 0.5) / 8 - 0.5, (y + 0.5) / 8 - 0.5) cells (clamped at the border), L2-normalised.
DescriptorSet DecodeFeatureMaps(const std::vector<float>& logits, const std::vector<float>& descriptors, int descriptor_dim,
                                const std::vector<float>& reliability, int hc, int wc, int num_features, int nms_radius,
                                double detection_threshold);

}  // namespace loopdetect
