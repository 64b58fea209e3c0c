// PNG and JPEG decoding with libpng / libjpeg, giving the pixels cv::imread gives (same library
// transforms, same output types), so that reading the datasets needs no libopencv_imgcodecs
// (see loopdetect/cv_io/cv_io.h for why). Encoding PNG for the CLI's plots.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

namespace loopdetect::internal {

enum class ImageCodec { kPng, kJpeg, kOther };

// From the first bytes of a file (at least 8 for PNG, 3 for JPEG).
ImageCodec DetectImageCodec(const std::string& first_bytes);

enum class DecodeStatus {
  kDecoded,
  // A case whose cv::imread result is not reproduced here (a JPEG in CMYK / YCCK, EXIF
  // orientation other than 1 with `flags` other than IMREAD_UNCHANGED, `flags` other than
  // IMREAD_UNCHANGED / GRAYSCALE / COLOR): the caller falls back to cv::imread.
  kNotHandled,
  kFailed,  // libpng / libjpeg error; `error` says which
};

// Decodes the PNG or JPEG file `path` as cv::imread(path, flags) would.
DecodeStatus DecodePngOrJpeg(const std::string& path, ImageCodec codec, int flags, cv::Mat* image, std::string* error);

// An 8-bit 1-, 3- (BGR) or 4-channel (BGRA) image as PNG bytes. IoError for other types or a
// libpng error.
std::string EncodePng(const cv::Mat& image);

}  // namespace loopdetect::internal
