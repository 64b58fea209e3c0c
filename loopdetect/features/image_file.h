// Checks and decoding of image files shared by the dataset readers and the feature extractor:
// every problem named with the file, none logged by OpenCV (a file that is not there is found
// with a stat before OpenCV sees it).
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace loopdetect::internal {

// What is wrong with the image file at `path`, found without decoding it (a stat, its first
// bytes and, for PNG and JPEG, its last KiB, or its chunk / segment structure when the end marker
// is not there: data appended after the image is allowed); empty when it looks decodable. One of
// "missing image", "not a regular file", "empty image file", "cannot read the image: <reason>",
// "not a decodable image (unknown or corrupt header)", "truncated PNG (no IEND chunk at its end)", "truncated JPEG (no end-of-image marker
// at its end)". A truncated JPEG must be caught here: OpenCV decodes it without an error, the
// missing part grey, and only logs a warning.
std::string ImageFileProblem(const std::string& path);

// Decodes `path` as cv::imread(path, flags) would (PNG and JPEG with libpng / libjpeg, other
// formats through the OpenCV I/O module, loopdetect/cv_io/cv_io.h) after the checks above. IoError
// "<path>: <problem><where>", the problem one of the above or "cannot decode image".
cv::Mat ReadImageFile(const std::string& path, int flags, const std::string& where = "");

}  // namespace loopdetect::internal
