// Pieces shared by several dataset readers.
#include <algorithm>

#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/readers.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/dataset/video_source.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {

std::vector<Frame> ListImageFrames(const std::string& folder, const std::vector<std::string>& extensions) {
  std::vector<std::string> names = ListFilesWithExtensions(folder, extensions);
  std::sort(names.begin(), names.end(), NaturalLess);
  std::vector<Frame> frames;
  frames.reserve(names.size());
  for (std::size_t k = 0; k < names.size(); ++k) {
    Frame f;
    f.index = static_cast<int>(k);
    f.image_path = ResolveIn(folder, names[k]);
    frames.push_back(f);
  }
  return frames;
}

DatasetContents ReadVideoFrames(const std::string& video_path, double default_frame_interval_s) {
  const VideoScan scan = ScanVideo(video_path);
  DatasetContents contents;
  contents.video_path = video_path;
  for (int k = 0; k < scan.num_frames; ++k) {
    Frame f;
    f.index = k;
    f.image_path = video_path + "#" + std::to_string(k);
    contents.frames.push_back(f);
  }
  if (!scan.timestamps_s.empty()) {
    contents.has_recorded_times = true;
    for (int k = 0; k < scan.num_frames; ++k) contents.frames[static_cast<std::size_t>(k)].timestamp_s = scan.timestamps_s[static_cast<std::size_t>(k)];
  } else if (scan.fps > 0.0) {
    AssignSyntheticTimes(1.0 / scan.fps, &contents.frames);
    contents.warnings.push_back(video_path + ": no usable frame times in the container; frames placed at " +
                                FormatNumber(scan.fps) + " fps");
  } else {
    AssignSyntheticTimes(default_frame_interval_s, &contents.frames);
    contents.warnings.push_back(video_path + ": neither frame times nor a frame rate in the container; frames placed " +
                                FormatNumber(default_frame_interval_s) + " s apart");
  }
  return contents;
}

void AttachPoses(const std::string& path, PoseFormat format, const CsvColumns& columns, bool frames_have_real_times,
                 double tolerance_s, const std::string& frames_what, DatasetContents* contents) {
  RequireFile(path, std::string(PoseFormatName(format)) + " poses");
  const std::vector<PoseSample> samples = ReadPoses(path, format, columns);
  const bool by_time = format == PoseFormat::kTum || (format == PoseFormat::kCsv && columns.time_column >= 0);
  if (!by_time) {
    AssignPositionsByOrder(samples, path, frames_what, &contents->frames, &contents->warnings);
    return;
  }
  if (!frames_have_real_times) {
    throw InvalidArgumentError(path + ": timestamped poses are matched to frames by time, but the frames (" + frames_what +
                               ") have no recorded times; give a times file or timestamps_from_filenames");
  }
  AssignPositionsByTime(samples, path, tolerance_s, &contents->frames, &contents->warnings);
}

void AttachOdometry(const std::string& path, PoseFormat format, double tolerance_s, DatasetContents* contents) {
  if (format != PoseFormat::kKitti && format != PoseFormat::kTum) {
    throw InvalidArgumentError(path + ": odometry files are kitti or tum, not " + PoseFormatName(format));
  }
  RequireFile(path, std::string(PoseFormatName(format)) + " odometry");
  const std::vector<PoseSample> samples = ReadPoses(path, format);
  if (format == PoseFormat::kKitti) {
    AssignOdometryByIndex(samples, path, &contents->frames, &contents->warnings);
    return;
  }
  if (!contents->has_recorded_times) {
    throw InvalidArgumentError(path + ": TUM odometry is matched to frames by time, but the frames have no recorded "
                               "times; give a times file or timestamps_from_filenames, or KITTI odometry (one pose "
                               "per frame)");
  }
  AssignOdometryByTime(samples, path, tolerance_s, &contents->frames, &contents->warnings);
}

DatasetContents ReadVideo(const DatasetOptions& options) {
  RequireFile(options.root, "video");
  return ReadVideoFrames(options.root, options.default_frame_interval_s);
}

}  // namespace loopdetect::internal
