// The 8-bit grey image every extractor works on (internal).
#pragma once

#include <opencv2/core/mat.hpp>

namespace loopdetect::internal {

// 8-bit grey from 8- or 16-bit grey, BGR or BGRA (16-bit scaled by 1/257); the input itself when
// it is already 8-bit grey. InvalidArgumentError for an empty image or another pixel type.
cv::Mat ToGrey8(const cv::Mat& image);

}  // namespace loopdetect::internal
