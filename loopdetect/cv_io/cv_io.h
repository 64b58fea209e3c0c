// OpenCV's image codecs (imgcodecs) and video readers (videoio) behind a module loaded with
// dlopen on first use. Linked directly they pull ~140 and ~244 shared libraries (GDAL,
// GStreamer, FFmpeg) into every process, which costs the CLI ~0.3 s per start even for
// `--version`; PNG and JPEG, the formats of the datasets, are decoded by image_decode.h with
// libpng / libjpeg instead, and only other image formats and video files load the module.
//
// The module (loopdetect_cv_io.so, built from module.cc) is searched, in order, at
// $LOOPDETECT_CV_IO_MODULE (a file path), next to the running executable (the build tree), at
// <executable dir>/../<libdir>/loopdetect/ (an installed CLI, wherever the prefix), in
// <libdir>/loopdetect/ beside a shared libloopdetect, and at the install path compiled in.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

namespace loopdetect::internal {

// A cv::VideoCapture seen through the module.
class VideoCaptureIo {
 public:
  virtual ~VideoCaptureIo() = default;
  // Opens with FFmpeg, then OpenCV's own MJPEG reader, when FFmpeg is available (trying every
  // backend on a file none decodes makes GStreamer log to stderr); without FFmpeg, any backend.
  virtual bool Open(const std::string& path) = 0;
  virtual bool IsOpened() const = 0;
  virtual void Release() = 0;
  virtual bool Grab() = 0;
  virtual bool Read(cv::Mat* image) = 0;
  virtual double Fps() const = 0;          // CAP_PROP_FPS
  virtual double PositionMs() const = 0;   // CAP_PROP_POS_MSEC
  virtual bool SeekFrame(int number) = 0;  // CAP_PROP_POS_FRAMES
};

// The module's entry points. Nothing throws across the boundary: errors come back as false plus
// a message.
struct CvIoFunctions {
  int abi_version;
  bool (*have_image_reader)(const std::string& path);
  // cv::imread(path, flags); false with `error` set when it throws or returns an empty image.
  bool (*imread)(const std::string& path, int flags, cv::Mat* image, std::string* error);
  VideoCaptureIo* (*new_video_capture)();
};

constexpr int kCvIoAbiVersion = 1;
constexpr const char* kCvIoEntryPoint = "loopdetect_cv_io_functions";

// The module's functions, loaded on first call (once per process: dlopen is process-wide).
// IoError naming every path tried when the module cannot be found or loaded.
const CvIoFunctions& CvIo();

// Whether CvIo() would succeed, without throwing; `why` gets the error otherwise.
bool CvIoAvailable(std::string* why = nullptr);

}  // namespace loopdetect::internal
