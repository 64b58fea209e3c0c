// A folder of images in natural name order, with optional times and poses files.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/readers.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

std::string JoinExtensions(const std::vector<std::string>& extensions) {
  std::string s;
  for (const std::string& e : extensions) s += (s.empty() ? "" : " ") + e;
  return s;
}

// Frames ordered by the time their file name stem gives ("1305031102.175304.png").
std::vector<Frame> FramesTimedByName(const std::string& folder, const std::vector<std::string>& extensions) {
  std::vector<std::pair<double, std::string>> timed;
  for (const std::string& name : ListFilesWithExtensions(folder, extensions)) {
    const std::string stem = std::filesystem::path(name).stem().string();
    double t = 0.0;
    if (!ParseDouble(stem, &t) || !std::isfinite(t)) {
      throw FormatError(ResolveIn(folder, name) + ": file name '" + stem +
                        "' is not a time in seconds (timestamps_from_filenames is set)");
    }
    timed.emplace_back(t, name);
  }
  std::sort(timed.begin(), timed.end());
  std::vector<Frame> frames;
  for (std::size_t k = 0; k < timed.size(); ++k) {
    if (k > 0 && timed[k].first == timed[k - 1].first) {
      throw FormatError(ResolveIn(folder, timed[k].second) + ": same time as " + timed[k - 1].second +
                        " (timestamps_from_filenames)");
    }
    Frame f;
    f.index = static_cast<int>(k);
    f.timestamp_s = timed[k].first;
    f.image_path = ResolveIn(folder, timed[k].second);
    frames.push_back(f);
  }
  return frames;
}

}  // namespace

DatasetContents ReadImageFolder(const DatasetOptions& options) {
  RequireFolder(options.root, "image folder");
  DatasetContents contents;
  contents.frames = options.timestamps_from_filenames ? FramesTimedByName(options.root, options.image_extensions)
                                                      : ListImageFrames(options.root, options.image_extensions);
  if (contents.frames.empty()) {
    throw IoError(options.root + ": no images with extension " + JoinExtensions(options.image_extensions) +
                  " (image folder)");
  }
  const std::string frames_what = "images in " + options.root;
  bool real_times = options.timestamps_from_filenames;
  if (!options.times_file.empty()) {
    RequireFile(options.times_file, "image times");
    AssignTimes(ReadTimes(options.times_file), options.times_file, frames_what, &contents.frames, &contents.warnings);
    real_times = true;
  } else if (!options.timestamps_from_filenames) {
    AssignSyntheticTimes(options.default_frame_interval_s, &contents.frames);
  }
  contents.has_recorded_times = real_times;
  if (!options.poses_file.empty()) {
    AttachPoses(options.poses_file, options.pose_format, options.csv_columns, real_times, options.pose_time_tolerance_s,
                frames_what, &contents);
  }
  return contents;
}

}  // namespace loopdetect::internal
