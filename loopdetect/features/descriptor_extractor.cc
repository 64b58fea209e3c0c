#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstring>
#include <numeric>

#include <opencv2/dnn.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "loopdetect/core/names.h"
#include "loopdetect/descriptor_set.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/grey_image.h"
#include "loopdetect/features/image_file.h"

namespace loopdetect {

bool IsBinary(DescriptorKind kind) { return kind == DescriptorKind::kOrb || kind == DescriptorKind::kBrisk || kind == DescriptorKind::kAkaze; }

std::string ToString(DescriptorKind kind) {
  switch (kind) {
    case DescriptorKind::kOrb: return "orb";
    case DescriptorKind::kBrisk: return "brisk";
    case DescriptorKind::kAkaze: return "akaze";
    case DescriptorKind::kSift: return "sift";
    case DescriptorKind::kLearned: return "learned";
  }
  return "unknown (" + std::to_string(static_cast<std::uint32_t>(kind)) + ")";
}

std::string DescribeKind(DescriptorKind kind, int width) {
  return ToString(kind) + " (" + std::to_string(width) + (IsBinary(kind) ? "-bit binary)" : " float)");
}

DescriptorKind KindOf(FeatureType type) {
  switch (type) {
    case FeatureType::kOrb: return DescriptorKind::kOrb;
    case FeatureType::kBrisk: return DescriptorKind::kBrisk;
    case FeatureType::kAkaze: return DescriptorKind::kAkaze;
    case FeatureType::kSift: return DescriptorKind::kSift;
    case FeatureType::kOnnx: return DescriptorKind::kLearned;
  }
  return DescriptorKind::kLearned;
}

Features ToFeatures(DescriptorSet set) {
  const std::size_t rows = set.binary() ? (set.width > 0 ? set.bytes.size() / static_cast<std::size_t>(set.row_bytes()) : 0)
                                        : (set.width > 0 ? set.floats.size() / static_cast<std::size_t>(set.width) : 0);
  if (set.width <= 0 || rows != set.keypoints.size() ||
      (set.binary() ? rows * static_cast<std::size_t>(set.row_bytes()) != set.bytes.size() : rows * static_cast<std::size_t>(set.width) != set.floats.size()))
    throw InvalidArgumentError("DescriptorSet of " + DescribeKind(set.kind, set.width) + " descriptors: " +
                               std::to_string(set.keypoints.size()) + " keypoints do not match the rows");
  Features f;
  f.keypoints = std::move(set.keypoints);
  f.image_width = set.image_width;
  f.image_height = set.image_height;
  f.kind = set.kind;
  f.width = set.width;
  if (set.kind == DescriptorKind::kOrb) {
    if (set.width != Descriptor256::kBits) throw InvalidArgumentError("an ORB DescriptorSet must be 256 bits wide, got " + std::to_string(set.width));
    f.descriptors.resize(rows);
    for (std::size_t i = 0; i < rows; ++i) f.descriptors[i] = Descriptor256::FromBytes(set.bytes.data() + i * Descriptor256::kBytes);
  } else if (set.binary()) {
    f.binary = std::move(set.bytes);
  } else {
    f.floats = std::move(set.floats);
  }
  return f;
}

DescriptorSet ToDescriptorSet(const Features& features) {
  DescriptorSet s;
  s.kind = features.kind;
  s.width = features.width;
  s.keypoints = features.keypoints;
  s.image_width = features.image_width;
  s.image_height = features.image_height;
  if (features.orb()) {
    s.bytes.resize(features.descriptors.size() * Descriptor256::kBytes);
    for (std::size_t i = 0; i < features.descriptors.size(); ++i) features.descriptors[i].ToBytes(s.bytes.data() + i * Descriptor256::kBytes);
  } else {
    s.bytes = features.binary;
    s.floats = features.floats;
  }
  return s;
}

std::string ToString(FeatureType type) {
  switch (type) {
    case FeatureType::kOrb: return "orb";
    case FeatureType::kBrisk: return "brisk";
    case FeatureType::kAkaze: return "akaze";
    case FeatureType::kSift: return "sift";
    case FeatureType::kOnnx: return "onnx";
  }
  return "unknown";
}

FeatureType ParseFeatureType(const std::string& name) {
  const std::string n = internal::CanonicalName(name);
  for (FeatureType t : {FeatureType::kOrb, FeatureType::kBrisk, FeatureType::kAkaze, FeatureType::kSift, FeatureType::kOnnx})
    if (n == ToString(t)) return t;
  throw InvalidArgumentError("unknown features type '" + name + "' (valid: orb, brisk, akaze, sift, onnx)");
}

std::string ToString(OnnxLayout layout) {
  switch (layout) {
    case OnnxLayout::kAuto: return "auto";
    case OnnxLayout::kXFeat: return "xfeat";
    case OnnxLayout::kSuperPoint: return "superpoint";
  }
  return "unknown";
}

OnnxLayout ParseOnnxLayout(const std::string& name) {
  const std::string n = internal::CanonicalName(name);
  for (OnnxLayout l : {OnnxLayout::kAuto, OnnxLayout::kXFeat, OnnxLayout::kSuperPoint})
    if (n == ToString(l)) return l;
  throw InvalidArgumentError("unknown onnx layout '" + name + "' (valid: auto, xfeat, superpoint)");
}

void DescriptorExtractorOptions::Check() const {
  std::string errors;
  if (num_features < 1) errors += " num_features must be >= 1;";
  if (clahe && !(clahe_clip_limit > 0.0)) errors += " clahe_clip_limit must be > 0;";
  if (clahe && clahe_tiles < 1) errors += " clahe_tiles must be >= 1;";
  if (type == FeatureType::kOnnx && model.empty()) errors += " model: an ONNX file is needed for type onnx;";
  if (onnx_input_width < 0 || onnx_input_height < 0 || (onnx_input_width == 0) != (onnx_input_height == 0))
    errors += " onnx_input_width / onnx_input_height must both be 0 or both > 0;";
  if (onnx_input_width % 8 != 0 || onnx_input_height % 8 != 0) errors += " onnx_input_width / onnx_input_height must be multiples of 8;";
  if (nms_radius < 0) errors += " nms_radius must be >= 0;";
  if (!(detection_threshold >= 0.0 && detection_threshold < 1.0)) errors += " detection_threshold must be in [0, 1);";
  if (type == FeatureType::kOrb) {
    try {
      orb.Check();
    } catch (const InvalidArgumentError& e) {
      errors += std::string(" orb: ") + e.what() + ";";
    }
  }
  if (!errors.empty()) throw InvalidArgumentError("DescriptorExtractorOptions:" + errors);
}

namespace {


// Keeps the `n` strongest keypoints (ties: input order), as cv::KeyPointsFilter::retainBest
// does not promise a stable order.
void RetainBest(std::vector<cv::KeyPoint>* keypoints, int n) {
  if (static_cast<int>(keypoints->size()) <= n) return;
  std::stable_sort(keypoints->begin(), keypoints->end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
  keypoints->resize(static_cast<std::size_t>(n));
}

Keypoint FromCv(const cv::KeyPoint& k) {
  Keypoint p;
  p.x = k.pt.x;
  p.y = k.pt.y;
  p.size = k.size;
  p.angle = k.angle < 0.f ? 0.f : k.angle;
  p.response = k.response;
  p.octave = k.octave & 0xFF;
  return p;
}

float Bilinear(const float* map, int hc, int wc, float u, float v) {
  u = std::clamp(u, 0.f, static_cast<float>(wc - 1));
  v = std::clamp(v, 0.f, static_cast<float>(hc - 1));
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  const int x1 = std::min(x0 + 1, wc - 1), y1 = std::min(y0 + 1, hc - 1);
  const float a = u - static_cast<float>(x0), b = v - static_cast<float>(y0);
  return (1 - a) * (1 - b) * map[y0 * wc + x0] + a * (1 - b) * map[y0 * wc + x1] + (1 - a) * b * map[y1 * wc + x0] + a * b * map[y1 * wc + x1];
}

}  // namespace

DescriptorSet DecodeFeatureMaps(const std::vector<float>& logits, const std::vector<float>& descriptors, int descriptor_dim,
                                const std::vector<float>& reliability, int hc, int wc, int num_features, int nms_radius,
                                double detection_threshold) {
  const std::size_t cells = static_cast<std::size_t>(hc) * static_cast<std::size_t>(wc);
  if (hc < 1 || wc < 1 || descriptor_dim < 1 || logits.size() != 65 * cells || descriptors.size() != static_cast<std::size_t>(descriptor_dim) * cells ||
      (!reliability.empty() && reliability.size() != cells))
    throw InvalidArgumentError("DecodeFeatureMaps: map sizes do not match " + std::to_string(hc) + " x " + std::to_string(wc) + " cells");
  const int h = hc * 8, w = wc * 8;
  // Softmax over the 65 channels of each cell, dustbin dropped, depth-to-space.
  std::vector<float> heat(static_cast<std::size_t>(h) * static_cast<std::size_t>(w));
  for (int cy = 0; cy < hc; ++cy)
    for (int cx = 0; cx < wc; ++cx) {
      const std::size_t cell = static_cast<std::size_t>(cy) * wc + cx;
      float m = -INFINITY;
      for (int k = 0; k < 65; ++k) m = std::max(m, logits[k * cells + cell]);
      double sum = 0.0;
      for (int k = 0; k < 65; ++k) sum += std::exp(static_cast<double>(logits[k * cells + cell] - m));
      for (int k = 0; k < 64; ++k)
        heat[static_cast<std::size_t>(cy * 8 + k / 8) * w + cx * 8 + k % 8] =
            static_cast<float>(std::exp(static_cast<double>(logits[k * cells + cell] - m)) / sum);
    }
  struct Candidate {
    float score;
    int x, y;
  };
  std::vector<Candidate> candidates;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float v = heat[static_cast<std::size_t>(y) * w + x];
      if (!(v > detection_threshold)) continue;
      bool is_max = true;
      for (int yy = std::max(0, y - nms_radius); yy <= std::min(h - 1, y + nms_radius) && is_max; ++yy)
        for (int xx = std::max(0, x - nms_radius); xx <= std::min(w - 1, x + nms_radius); ++xx)
          if (heat[static_cast<std::size_t>(yy) * w + xx] > v) {
            is_max = false;
            break;
          }
      if (!is_max) continue;
      const float u = (static_cast<float>(x) + 0.5f) / 8.f - 0.5f, vv = (static_cast<float>(y) + 0.5f) / 8.f - 0.5f;
      const float r = reliability.empty() ? 1.f : Bilinear(reliability.data(), hc, wc, u, vv);
      candidates.push_back({v * r, x, y});
    }
  std::stable_sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  if (candidates.size() > static_cast<std::size_t>(num_features)) candidates.resize(static_cast<std::size_t>(num_features));
  DescriptorSet out;
  out.kind = DescriptorKind::kLearned;
  out.width = descriptor_dim;
  out.image_width = w;
  out.image_height = h;
  out.floats.resize(candidates.size() * static_cast<std::size_t>(descriptor_dim));
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const Candidate& c = candidates[i];
    Keypoint k;
    k.x = static_cast<float>(c.x);
    k.y = static_cast<float>(c.y);
    k.size = 8.f;
    k.response = c.score;
    out.keypoints.push_back(k);
    const float u = (static_cast<float>(c.x) + 0.5f) / 8.f - 0.5f, v = (static_cast<float>(c.y) + 0.5f) / 8.f - 0.5f;
    float* row = out.floats.data() + i * static_cast<std::size_t>(descriptor_dim);
    double norm = 0.0;
    for (int d = 0; d < descriptor_dim; ++d) {
      row[d] = Bilinear(descriptors.data() + static_cast<std::size_t>(d) * cells, hc, wc, u, v);
      norm += static_cast<double>(row[d]) * row[d];
    }
    if (norm > 0.0)
      for (int d = 0; d < descriptor_dim; ++d) row[d] = static_cast<float>(row[d] / std::sqrt(norm));
  }
  return out;
}

struct DescriptorExtractor::Impl {
  DescriptorExtractorOptions options;
  cv::Ptr<cv::CLAHE> clahe;
  cv::Ptr<cv::Feature2D> detector;  // brisk, akaze, sift
  std::unique_ptr<FeatureExtractor> orb;
  cv::dnn::Net net;
  std::vector<std::string> output_names;
  mutable DescriptorKind kind = DescriptorKind::kLearned;
};

DescriptorExtractor::DescriptorExtractor(const DescriptorExtractorOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  impl_->kind = KindOf(options.type);
  if (options.clahe) impl_->clahe = cv::createCLAHE(options.clahe_clip_limit, cv::Size(options.clahe_tiles, options.clahe_tiles));
  switch (options.type) {
    case FeatureType::kOrb: {
      FeatureExtractorOptions orb = options.orb;
      orb.num_features = options.num_features;
      orb.clahe = false;  // equalised here, like every type
      impl_->orb = std::make_unique<FeatureExtractor>(orb);
      break;
    }
    case FeatureType::kBrisk:
      impl_->detector = cv::BRISK::create();
      break;
    case FeatureType::kAkaze:
      impl_->detector = cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3);
      break;
    case FeatureType::kSift:
      impl_->detector = cv::SIFT::create(options.num_features);
      break;
    case FeatureType::kOnnx: {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(options.model, ec)) throw IoError(options.model + ": no such ONNX model file");
      try {
        impl_->net = cv::dnn::readNetFromONNX(options.model);
      } catch (const cv::Exception& e) {
        throw FormatError(options.model + ": OpenCV cannot read this ONNX model: " + e.what());
      }
      if (impl_->net.empty()) throw FormatError(options.model + ": OpenCV read an empty network");
      impl_->output_names = impl_->net.getUnconnectedOutLayersNames();
      break;
    }
  }
}

DescriptorExtractor::~DescriptorExtractor() = default;
DescriptorExtractor::DescriptorExtractor(DescriptorExtractor&&) noexcept = default;
DescriptorExtractor& DescriptorExtractor::operator=(DescriptorExtractor&&) noexcept = default;
DescriptorKind DescriptorExtractor::kind() const { return impl_->kind; }
const DescriptorExtractorOptions& DescriptorExtractor::options() const { return impl_->options; }

DescriptorSet DescriptorExtractor::Extract(const cv::Mat& image) const {
  const DescriptorExtractorOptions& o = impl_->options;
  cv::Mat grey = internal::ToGrey8(image);
  if (impl_->clahe) {
    cv::Mat eq;
    impl_->clahe->apply(grey, eq);
    grey = eq;
  } else if (o.equalize_histogram) {
    cv::Mat eq;
    cv::equalizeHist(grey, eq);
    grey = eq;
  }
  DescriptorSet out;
  if (o.type == FeatureType::kOrb) {
    const Features f = impl_->orb->Extract(grey);
    out.kind = DescriptorKind::kOrb;
    out.width = 256;
    out.keypoints = f.keypoints;
    out.bytes.resize(f.descriptors.size() * Descriptor256::kBytes);
    for (std::size_t i = 0; i < f.descriptors.size(); ++i) f.descriptors[i].ToBytes(out.bytes.data() + i * Descriptor256::kBytes);
  } else if (o.type != FeatureType::kOnnx) {
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    impl_->detector->detect(grey, keypoints);
    RetainBest(&keypoints, o.num_features);
    impl_->detector->compute(grey, keypoints, descriptors);
    out.kind = impl_->kind;
    for (const cv::KeyPoint& k : keypoints) out.keypoints.push_back(FromCv(k));
    if (o.type == FeatureType::kSift) {
      out.width = 128;
      if (!descriptors.empty() && (descriptors.type() != CV_32F || descriptors.cols != 128))
        throw InvalidArgumentError("SIFT gave descriptors of an unexpected type");
      out.floats.resize(keypoints.size() * 128);
      for (int r = 0; r < descriptors.rows; ++r) std::memcpy(out.floats.data() + r * 128, descriptors.ptr<float>(r), 128 * sizeof(float));
    } else {
      out.width = o.type == FeatureType::kBrisk ? 512 : 486;
      const int row_bytes = out.row_bytes();
      if (!descriptors.empty() && (descriptors.type() != CV_8U || descriptors.cols != row_bytes))
        throw InvalidArgumentError(ToString(o.type) + " gave " + std::to_string(descriptors.cols) + "-byte descriptors, expected " + std::to_string(row_bytes));
      out.bytes.resize(keypoints.size() * static_cast<std::size_t>(row_bytes));
      for (int r = 0; r < descriptors.rows; ++r) std::memcpy(out.bytes.data() + r * row_bytes, descriptors.ptr<std::uint8_t>(r), static_cast<std::size_t>(row_bytes));
    }
  } else {
    int in_w = o.onnx_input_width, in_h = o.onnx_input_height;
    if (in_w == 0) {
      in_w = grey.cols / 32 * 32;
      in_h = grey.rows / 32 * 32;
      if (in_w == 0 || in_h == 0) throw InvalidArgumentError("DescriptorExtractor: image smaller than 32 x 32 for the ONNX network");
    }
    cv::Mat resized;
    if (grey.cols == in_w && grey.rows == in_h) resized = grey;
    else cv::resize(grey, resized, cv::Size(in_w, in_h), 0, 0, cv::INTER_AREA);
    cv::Mat input;
    resized.convertTo(input, CV_32F, 1.0 / 255.0);
    const cv::Mat blob = cv::dnn::blobFromImage(input);
    std::vector<cv::Mat> outputs;
    try {
      impl_->net.setInput(blob);
      impl_->net.forward(outputs, impl_->output_names);
    } catch (const cv::Exception& e) {
      throw InvalidArgumentError(o.model + ": the network failed on a " + std::to_string(in_w) + " x " + std::to_string(in_h) + " input: " + e.what());
    }
    const int hc = in_h / 8, wc = in_w / 8;
    int logits = -1, reliability = -1, descriptors = -1;
    for (std::size_t i = 0; i < outputs.size(); ++i) {
      const cv::Mat& m = outputs[i];
      if (m.dims != 4 || m.size[0] != 1 || m.size[2] != hc || m.size[3] != wc || m.type() != CV_32F)
        throw FormatError(o.model + ": output " + impl_->output_names[i] + " is not a float 1 x C x " + std::to_string(hc) + " x " + std::to_string(wc) + " map");
      const int c = m.size[1];
      if (c == 65 && logits < 0) logits = static_cast<int>(i);
      else if (c == 1 && reliability < 0) reliability = static_cast<int>(i);
      else descriptors = static_cast<int>(i);
    }
    const bool xfeat = o.onnx_layout == OnnxLayout::kXFeat || (o.onnx_layout == OnnxLayout::kAuto && reliability >= 0);
    if (logits < 0 || descriptors < 0 || (xfeat && reliability < 0))
      throw FormatError(o.model + ": outputs do not match the " + std::string(xfeat ? "XFeat" : "SuperPoint") +
                        " layout (a 65-channel score map, a descriptor map" + (xfeat ? ", a 1-channel reliability map)" : ")"));
    auto flat = [](const cv::Mat& m) { return std::vector<float>(m.ptr<float>(), m.ptr<float>() + m.total()); };
    const std::vector<float> rel = xfeat ? flat(outputs[static_cast<std::size_t>(reliability)]) : std::vector<float>{};
    out = DecodeFeatureMaps(flat(outputs[static_cast<std::size_t>(logits)]), flat(outputs[static_cast<std::size_t>(descriptors)]),
                            outputs[static_cast<std::size_t>(descriptors)].size[1], rel, hc, wc, o.num_features, o.nms_radius,
                            o.detection_threshold);
    const float sx = static_cast<float>(grey.cols) / static_cast<float>(in_w), sy = static_cast<float>(grey.rows) / static_cast<float>(in_h);
    for (Keypoint& k : out.keypoints) {
      k.x = (k.x + 0.5f) * sx - 0.5f;
      k.y = (k.y + 0.5f) * sy - 0.5f;
      k.size *= sx;
    }
    impl_->kind = DescriptorKind::kLearned;
  }
  out.image_width = grey.cols;
  out.image_height = grey.rows;
  return out;
}

DescriptorSet DescriptorExtractor::ExtractFromFile(const std::string& path) const {
  return Extract(internal::ReadImageFile(path, cv::IMREAD_GRAYSCALE));
}

}  // namespace loopdetect
