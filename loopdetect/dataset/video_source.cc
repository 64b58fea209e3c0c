#include "loopdetect/dataset/video_source.h"

#include <opencv2/imgproc.hpp>

#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

// The library does not print: the module opens with FFmpeg (then OpenCV's own MJPEG reader)
// when FFmpeg is there, since trying every backend on a file none can decode makes GStreamer
// and the image-sequence backend log to stderr.
bool OpenCapture(const std::string& path, VideoCaptureIo* capture) { return capture->Open(path); }

}  // namespace

VideoScan ScanVideo(const std::string& path) {
  const std::unique_ptr<VideoCaptureIo> capture(CvIo().new_video_capture());
  if (!OpenCapture(path, capture.get())) throw IoError(path + ": cannot open video (no installed backend decodes it)");
  VideoScan scan;
  scan.fps = capture->Fps();
  if (!(scan.fps > 0.0) || scan.fps > 1e4) scan.fps = 0.0;
  bool times_usable = true;
  while (capture->Grab()) {
    const double t = capture->PositionMs() / 1000.0;
    if (!scan.timestamps_s.empty() && !(t > scan.timestamps_s.back())) times_usable = false;
    if (!(t >= 0.0)) times_usable = false;
    scan.timestamps_s.push_back(t);
  }
  scan.num_frames = static_cast<int>(scan.timestamps_s.size());
  if (scan.num_frames == 0) throw IoError(path + ": video has no readable frame");
  if (!times_usable || scan.num_frames < 2) scan.timestamps_s.clear();
  return scan;
}

VideoSource::VideoSource(std::string path, bool grayscale) : path_(std::move(path)), grayscale_(grayscale) {}

cv::Mat VideoSource::Read(int number) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string where = path_ + ": frame " + std::to_string(number);
  if (!capture_) capture_.reset(CvIo().new_video_capture());
  if (!capture_->IsOpened()) {
    if (!OpenCapture(path_, capture_.get())) throw IoError(path_ + ": cannot open video (no installed backend decodes it)");
    next_ = 0;
  }
  if (number < next_ || number > next_ + kMaxGrabAhead) {
    ++num_seeks_;
    if (!capture_->SeekFrame(number)) {
      // Backends that cannot seek: restart and read forward.
      capture_->Release();
      if (!OpenCapture(path_, capture_.get())) throw IoError(path_ + ": cannot reopen video");
      next_ = 0;
    } else {
      next_ = number;
    }
  }
  while (next_ < number) {
    if (!capture_->Grab()) {
      capture_->Release();
      throw IoError(where + ": cannot read up to this frame (video ends at frame " + std::to_string(next_) + ")");
    }
    ++next_;
  }
  cv::Mat image;
  if (!capture_->Read(&image) || image.empty()) {
    capture_->Release();  // the position is unknown now; reopen on the next call
    throw IoError(where + ": cannot decode frame");
  }
  ++next_;
  if (grayscale_ && image.channels() == 3) {
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    return grey;
  }
  if (grayscale_ && image.channels() == 4) {
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
    return grey;
  }
  return image;
}

}  // namespace loopdetect::internal
