// St. Lucia multiple-times-of-day runs (Glover et al., ICRA 2010): ROOT/webcam_video.avi and
// ROOT/fGPS.txt, one "latitude,longitude" row per video frame. A folder of extracted frames
// (ROOT/frames/) may stand in for the video.
#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/readers.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {

DatasetContents ReadStLucia(const DatasetOptions& options) {
  RequireFolder(options.root, "St. Lucia run folder");
  const std::string video_path = ResolveIn(options.root, options.stlucia_video);
  const std::string frames_dir = ResolveIn(options.root, options.stlucia_frames_folder);
  DatasetContents contents;
  std::string frames_what;
  if (!options.stlucia_video.empty() && IsRegularFile(video_path)) {
    contents = ReadVideoFrames(video_path, options.default_frame_interval_s);
    frames_what = "frames of " + video_path;
  } else if (!options.stlucia_frames_folder.empty() && IsFolder(frames_dir)) {
    contents.frames = ListImageFrames(frames_dir, options.image_extensions);
    if (contents.frames.empty()) throw IoError(frames_dir + ": no images (St. Lucia frames folder)");
    AssignSyntheticTimes(options.default_frame_interval_s, &contents.frames);
    frames_what = "images in " + frames_dir;
  } else {
    throw IoError(options.root + ": neither the video " + video_path + " nor the frames folder " + frames_dir +
                  " exists (St. Lucia run folder)");
  }
  if (!options.stlucia_gps_file.empty()) {
    const std::string gps_path = ResolveIn(options.root, options.stlucia_gps_file);
    RequireFile(gps_path, "St. Lucia GPS");
    AttachPoses(gps_path, PoseFormat::kCsv, options.stlucia_gps_columns, contents.has_recorded_times, options.pose_time_tolerance_s,
                frames_what, &contents);
  }
  return contents;
}

}  // namespace loopdetect::internal
