// One reader per dataset layout. Each lists the dataset's full frame sequence with times and
// positions; Dataset::Open then applies the selection and drops unreadable frames.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "loopdetect/camera.h"
#include "loopdetect/dataset.h"

namespace loopdetect::internal {

struct DatasetContents {
  std::vector<Frame> frames;  // full sequence, in order, Frame::index set
  std::optional<CameraIntrinsics> intrinsics;
  std::vector<std::string> warnings;
  std::string video_path;  // non-empty when frames are decoded from this video
  // Frame times come from the data (times file, file names, video container), not from
  // default_frame_interval_s: timestamped poses can be matched to them.
  bool has_recorded_times = false;
};

DatasetContents ReadKitti(const DatasetOptions& options);
DatasetContents ReadNewCollege(const DatasetOptions& options);
DatasetContents ReadStLucia(const DatasetOptions& options);
DatasetContents ReadImageFolder(const DatasetOptions& options);
DatasetContents ReadVideo(const DatasetOptions& options);

// Frames of `video_path` with times from the container (or the default interval, with a warning).
DatasetContents ReadVideoFrames(const std::string& video_path, double default_frame_interval_s);

// Images of `folder` with the given extensions in natural name order, Frame::index = position.
std::vector<Frame> ListImageFrames(const std::string& folder, const std::vector<std::string>& extensions);

// Reads the position file with `format`, then matches by order or by time as DatasetOptions
// documents. `frames_what` describes where the frames came from, for messages.
void AttachPoses(const std::string& path, PoseFormat format, const CsvColumns& columns, bool frames_have_real_times,
                 double tolerance_s, const std::string& frames_what, DatasetContents* contents);

// Reads the odometry file (kKitti: pose k -> the frame with Frame::index k; kTum: by timestamp)
// into the frames' odometry fields; see DatasetOptions::odometry_file for the errors.
void AttachOdometry(const std::string& path, PoseFormat format, double tolerance_s, DatasetContents* contents);

}  // namespace loopdetect::internal
