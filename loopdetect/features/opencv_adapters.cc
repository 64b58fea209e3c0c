#include "loopdetect/opencv_adapters.h"

#include <string>

#include <opencv2/calib3d.hpp>

#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

cv::Matx33d CameraMatrix(const CameraIntrinsics& k) { return {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0}; }

}  // namespace

Features FeaturesFromOpenCv(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors, cv::Size image_size,
                            const std::optional<KeypointUndistortion>& undistortion) {
  if (descriptors.rows != static_cast<int>(keypoints.size()))
    throw InvalidArgumentError(std::to_string(keypoints.size()) + " keypoints but " + std::to_string(descriptors.rows) +
                               " descriptor rows");
  if (!keypoints.empty() && (descriptors.type() != CV_8UC1 || descriptors.cols != Descriptor256::kBytes))
    throw InvalidArgumentError("descriptors must be CV_8UC1 with " + std::to_string(Descriptor256::kBytes) +
                               " columns (256-bit binary), got type " + std::to_string(descriptors.type()) + " with " +
                               std::to_string(descriptors.cols) + " columns");
  if (image_size.width <= 0 || image_size.height <= 0) throw InvalidArgumentError("image size must be positive");
  Features f;
  f.image_width = image_size.width;
  f.image_height = image_size.height;
  f.keypoints.reserve(keypoints.size());
  f.descriptors.reserve(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    const cv::KeyPoint& k = keypoints[i];
    f.keypoints.push_back({k.pt.x, k.pt.y, k.size, k.angle, k.response, k.octave});
    f.descriptors.push_back(Descriptor256::FromBytes(descriptors.ptr<std::uint8_t>(static_cast<int>(i))));
  }
  if (undistortion && !undistortion->distortion.empty() && !keypoints.empty()) {
    const std::size_t nd = undistortion->distortion.size();
    if (nd != 4 && nd != 5 && nd != 8) throw InvalidArgumentError("distortion needs 4, 5 or 8 coefficients, got " + std::to_string(nd));
    if (!undistortion->distorted_intrinsics.valid() || !undistortion->intrinsics.valid())
      throw InvalidArgumentError("undistortion needs valid intrinsics (fx, fy > 0)");
    std::vector<cv::Point2f> in, out;
    in.reserve(keypoints.size());
    for (const cv::KeyPoint& k : keypoints) in.push_back(k.pt);
    cv::undistortPoints(in, out, CameraMatrix(undistortion->distorted_intrinsics), undistortion->distortion, cv::noArray(),
                        CameraMatrix(undistortion->intrinsics));
    for (std::size_t i = 0; i < out.size(); ++i) {
      f.keypoints[i].x = out[i].x;
      f.keypoints[i].y = out[i].y;
    }
  }
  return f;
}

std::vector<cv::KeyPoint> ToOpenCvKeypoints(const Features& features) {
  std::vector<cv::KeyPoint> out;
  out.reserve(features.keypoints.size());
  for (const Keypoint& k : features.keypoints) out.emplace_back(cv::Point2f(k.x, k.y), k.size, k.angle, k.response, k.octave);
  return out;
}

cv::Mat ToOpenCvDescriptors(const Features& features) {
  cv::Mat out(static_cast<int>(features.descriptors.size()), Descriptor256::kBytes, CV_8UC1);
  for (std::size_t i = 0; i < features.descriptors.size(); ++i) features.descriptors[i].ToBytes(out.ptr<std::uint8_t>(static_cast<int>(i)));
  return out;
}

}  // namespace loopdetect
