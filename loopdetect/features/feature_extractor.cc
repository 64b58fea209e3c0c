#include "loopdetect/features.h"

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "loopdetect/errors.h"
#include "loopdetect/features/grey_image.h"
#include "loopdetect/features/image_file.h"

namespace loopdetect {

void FeatureExtractorOptions::Check() const {
  std::string errors;
  if (num_features < 1) errors += " num_features must be >= 1 (got " + std::to_string(num_features) + ");";
  if (!(scale_factor > 1.0 && scale_factor <= 4.0)) errors += " scale_factor must be in (1, 4] (got " + std::to_string(scale_factor) + ");";
  if (num_levels < 1 || num_levels > 32) errors += " num_levels must be in 1..32 (got " + std::to_string(num_levels) + ");";
  if (fast_threshold < 1 || fast_threshold > 254) errors += " fast_threshold must be in 1..254 (got " + std::to_string(fast_threshold) + ");";
  if (edge_threshold < 0) errors += " edge_threshold must be >= 0;";
  if (patch_size < 2) errors += " patch_size must be >= 2;";
  if (clahe && !(clahe_clip_limit > 0.0)) errors += " clahe_clip_limit must be > 0;";
  if (clahe && clahe_tiles < 1) errors += " clahe_tiles must be >= 1;";
  if (!errors.empty()) throw InvalidArgumentError("invalid feature extractor options:" + errors);
}

struct FeatureExtractor::Impl {
  FeatureExtractorOptions options;
  cv::Ptr<cv::ORB> orb;
  cv::Ptr<cv::CLAHE> clahe;
};

FeatureExtractor::FeatureExtractor(const FeatureExtractorOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  impl_->orb = cv::ORB::create(options.num_features, static_cast<float>(options.scale_factor), options.num_levels,
                               options.edge_threshold, 0, 2,
                               options.score == OrbScore::kHarris ? cv::ORB::HARRIS_SCORE : cv::ORB::FAST_SCORE,
                               options.patch_size, options.fast_threshold);
  if (options.clahe)
    impl_->clahe = cv::createCLAHE(options.clahe_clip_limit, cv::Size(options.clahe_tiles, options.clahe_tiles));
}

FeatureExtractor::~FeatureExtractor() = default;
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept = default;

const FeatureExtractorOptions& FeatureExtractor::options() const { return impl_->options; }

namespace internal {

cv::Mat ToGrey8(const cv::Mat& image) {
  if (image.empty()) throw InvalidArgumentError("cannot extract features from an empty image");
  cv::Mat grey;
  switch (image.type()) {
    case CV_8UC1: grey = image; break;
    case CV_8UC3: cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY); break;
    case CV_8UC4: cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY); break;
    case CV_16UC1: image.convertTo(grey, CV_8U, 1.0 / 257.0); break;
    case CV_16UC3:
    case CV_16UC4: {
      cv::Mat g16;
      cv::cvtColor(image, g16, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
      g16.convertTo(grey, CV_8U, 1.0 / 257.0);
      break;
    }
    default:
      throw InvalidArgumentError("unsupported image type (OpenCV type " + std::to_string(image.type()) +
                                 "): expected 8-bit or 16-bit grey, BGR or BGRA");
  }
  return grey;
}

}  // namespace internal

Features FeatureExtractor::Extract(const cv::Mat& image) const {
  cv::Mat grey = internal::ToGrey8(image);
  if (impl_->clahe) {
    cv::Mat equalised;
    impl_->clahe->apply(grey, equalised);
    grey = equalised;
  }
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  impl_->orb->detectAndCompute(grey, cv::noArray(), keypoints, descriptors);

  Features features;
  features.image_width = image.cols;
  features.image_height = image.rows;
  if (descriptors.empty()) return features;
  features.keypoints.reserve(keypoints.size());
  features.descriptors.reserve(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    const cv::KeyPoint& k = keypoints[i];
    features.keypoints.push_back({k.pt.x, k.pt.y, k.size, k.angle, k.response, k.octave});
    features.descriptors.push_back(Descriptor256::FromBytes(descriptors.ptr<std::uint8_t>(static_cast<int>(i))));
  }
  return features;
}

Features FeatureExtractor::ExtractFromFile(const std::string& path) const {
  const cv::Mat image = internal::ReadImageFile(path, cv::IMREAD_UNCHANGED);
  try {
    return Extract(image);
  } catch (const InvalidArgumentError& e) {
    throw FormatError(path + ": " + e.what());  // the file's fault, not the caller's
  }
}

}  // namespace loopdetect
