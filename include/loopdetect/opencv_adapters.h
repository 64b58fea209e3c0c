// Conversions between the types a SLAM front end has (ORB-SLAM style std::vector<cv::KeyPoint>
// plus a descriptor cv::Mat) and loopdetect's Features.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "loopdetect/camera.h"
#include "loopdetect/features.h"

namespace loopdetect {

// How the keypoints relate to the pinhole camera the detector's CameraIntrinsics describe.
struct KeypointUndistortion {
  // Distortion coefficients of the camera that took the image, in OpenCV's order (k1, k2, p1,
  // p2[, k3[, k4, k5, k6]]); empty = the keypoints are already undistorted (pinhole) and are
  // taken as they are.
  std::vector<double> distortion;
  // The camera matrix of the distorted image (its fx, fy, cx, cy); the keypoints are mapped to
  // the pinhole camera `intrinsics` (often the same values).
  CameraIntrinsics distorted_intrinsics;
  CameraIntrinsics intrinsics;
};

// keypoints[i] is described by row i of `descriptors` (CV_8UC1, 32 columns: 256-bit ORB / BRIEF).
// image_size is the size of the image they were found in (pixels). With `undistortion`, keypoint
// positions are undistorted first (the pose of a verified loop needs pinhole keypoints; size,
// angle, response and octave are kept). InvalidArgumentError for another descriptor type or
// width, or a row count that differs from the keypoint count.
Features FeaturesFromOpenCv(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors, cv::Size image_size,
                            const std::optional<KeypointUndistortion>& undistortion = std::nullopt);

std::vector<cv::KeyPoint> ToOpenCvKeypoints(const Features& features);
cv::Mat ToOpenCvDescriptors(const Features& features);  // N x 32, CV_8UC1

}  // namespace loopdetect
