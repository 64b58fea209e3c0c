// loopdetect_cv_io.so: the only code linked to libopencv_imgcodecs and libopencv_videoio (see
// cv_io.h). Built as a MODULE library, never linked: the library dlopens it.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "loopdetect/cv_io/cv_io.h"

namespace loopdetect::internal {
namespace {

class VideoCaptureModule final : public VideoCaptureIo {
 public:
  bool Open(const std::string& path) override {
    try {
      if (!cv::videoio_registry::hasBackend(cv::CAP_FFMPEG)) return capture_.open(path, cv::CAP_ANY);
      return capture_.open(path, cv::CAP_FFMPEG) || capture_.open(path, cv::CAP_OPENCV_MJPEG);
    } catch (const cv::Exception&) {
      return false;
    }
  }
  bool IsOpened() const override { return capture_.isOpened(); }
  void Release() override { capture_.release(); }
  bool Grab() override {
    try {
      return capture_.grab();
    } catch (const cv::Exception&) {
      return false;
    }
  }
  bool Read(cv::Mat* image) override {
    try {
      return capture_.read(*image);
    } catch (const cv::Exception&) {
      return false;
    }
  }
  double Fps() const override { return capture_.get(cv::CAP_PROP_FPS); }
  double PositionMs() const override { return capture_.get(cv::CAP_PROP_POS_MSEC); }
  bool SeekFrame(int number) override {
    try {
      return capture_.set(cv::CAP_PROP_POS_FRAMES, number);
    } catch (const cv::Exception&) {
      return false;
    }
  }

 private:
  cv::VideoCapture capture_;
};

bool HaveImageReader(const std::string& path) {
  try {
    return cv::haveImageReader(path);
  } catch (const cv::Exception&) {
    return false;
  }
}

bool Imread(const std::string& path, int flags, cv::Mat* image, std::string* error) {
  try {
    *image = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    *error = e.what();
    return false;
  }
  if (image->empty()) error->clear();
  return !image->empty();
}

VideoCaptureIo* NewVideoCapture() { return new VideoCaptureModule(); }

const CvIoFunctions kFunctions = {kCvIoAbiVersion, &HaveImageReader, &Imread, &NewVideoCapture};

}  // namespace
}  // namespace loopdetect::internal

extern "C" __attribute__((visibility("default"))) const loopdetect::internal::CvIoFunctions* loopdetect_cv_io_functions() {
  return &loopdetect::internal::kFunctions;
}
