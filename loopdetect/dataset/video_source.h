// Frames of a video file through cv::VideoCapture (in the OpenCV I/O module loaded on first use,
// loopdetect/cv_io/cv_io.h): one scan at Open for the frame count and
// times, then decoding on demand with sequential reads (seeking only on jumps).
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "loopdetect/cv_io/cv_io.h"

namespace loopdetect::internal {

struct VideoScan {
  int num_frames = 0;
  // Per-frame time in seconds from CAP_PROP_POS_MSEC; empty when the container gives no usable
  // (strictly increasing) times.
  std::vector<double> timestamps_s;
  double fps = 0.0;  // CAP_PROP_FPS, 0 when unknown
};

// Reads `path` through once (grab only). IoError when it cannot be opened or has no frame.
VideoScan ScanVideo(const std::string& path);

class VideoSource {
 public:
  VideoSource(std::string path, bool grayscale);

  // Decodes frame `number` (0-based). Reads on from the current position when `number` is at or
  // a little after it, seeks otherwise. IoError naming the file and frame on failure.
  cv::Mat Read(int number);

  // Times the capture was repositioned (seek or reopen) since construction; sequential reads
  // keep it at 0.
  int num_seeks() const { return num_seeks_; }

 private:
  static constexpr int kMaxGrabAhead = 64;  // frames skipped by grabbing rather than seeking

  std::string path_;
  bool grayscale_;
  std::mutex mutex_;
  std::unique_ptr<VideoCaptureIo> capture_;  // created on the first Read
  int next_ = 0;  // number of the frame the next read() returns
  int num_seeks_ = 0;
};

}  // namespace loopdetect::internal
