// KITTI odometry: ROOT/sequences/NN/{image_0/000000.png..., times.txt, calib.txt}, ROOT/poses/NN.txt.
#include <cstdio>
#include <set>

#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/readers.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

std::string KittiImageName(int k) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", k);
  return name;
}

// Intrinsics from the "P<digit>:" line of calib.txt (3x4 projection matrix, row-major):
// fx = P[0], cx = P[2], fy = P[5], cy = P[6].
CameraIntrinsics ReadKittiCalibration(const std::string& path, char camera_digit) {
  const std::string key = std::string("P") + camera_digit + ":";
  for (const TextRow& row : ReadTextRows(path, ' ')) {
    if (row.fields.front() != key) continue;
    if (row.fields.size() != 13) {
      throw FormatError(AtLine(path, row.line, key + " needs 12 numbers (3x4 projection matrix), found " +
                                                   std::to_string(row.fields.size() - 1)));
    }
    double p[12];
    for (int k = 0; k < 12; ++k) p[k] = FieldAsDouble(path, row, k + 1, "projection matrix entry");
    CameraIntrinsics intrinsics;
    intrinsics.fx = p[0];
    intrinsics.cx = p[2];
    intrinsics.fy = p[5];
    intrinsics.cy = p[6];
    if (!intrinsics.valid()) {
      throw FormatError(AtLine(path, row.line, key + " focal lengths must be positive (fx " + FormatNumber(p[0]) +
                                                   ", fy " + FormatNumber(p[5]) + ")"));
    }
    return intrinsics;
  }
  throw FormatError(path + ": no line starting with '" + key + "' (projection matrix of " + "image_" + camera_digit + ")");
}

}  // namespace

DatasetContents ReadKitti(const DatasetOptions& options) {
  RequireFolder(options.root, "KITTI dataset root, the folder holding sequences/ and poses/");
  const std::string sequence_dir = ResolveIn(ResolveIn(options.root, "sequences"), options.sequence);
  RequireFolder(sequence_dir, "KITTI sequence " + options.sequence);
  const std::string image_dir = ResolveIn(sequence_dir, options.kitti_camera);
  RequireFolder(image_dir, "KITTI images of sequence " + options.sequence);

  DatasetContents contents;
  const std::vector<std::string> names = ListFilesWithExtensions(image_dir, {".png"});
  const std::set<std::string> present(names.begin(), names.end());

  const bool times_overridden = !options.times_file.empty();
  const std::string times_path = times_overridden ? options.times_file : ResolveIn(sequence_dir, "times.txt");
  std::vector<double> times;
  const bool have_times = times_overridden || IsRegularFile(times_path);
  if (have_times) {
    RequireFile(times_path, "KITTI times");
    times = ReadTimes(times_path);
    if (times.empty()) throw FormatError(times_path + ": no times (one line per frame expected)");
  }
  // times.txt lists the frames; without it, the images 000000.png, 000001.png, ... that exist.
  int num_frames = static_cast<int>(times.size());
  if (!have_times) {
    while (present.count(KittiImageName(num_frames)) > 0) ++num_frames;
    if (num_frames == 0) throw IoError(ResolveIn(image_dir, KittiImageName(0)) + ": missing image (first KITTI frame)");
    contents.warnings.push_back(times_path + ": missing; " + std::to_string(num_frames) +
                                " frames counted from the images, " + FormatNumber(options.default_frame_interval_s) +
                                " s apart");
  }
  for (int k = 0; k < num_frames; ++k) {
    Frame f;
    f.index = k;
    f.image_path = ResolveIn(image_dir, KittiImageName(k));
    contents.frames.push_back(f);
  }
  if (static_cast<int>(present.size()) > num_frames && have_times) {
    contents.warnings.push_back(image_dir + ": holds " + std::to_string(present.size()) + " PNG images but " + times_path +
                                " lists " + std::to_string(num_frames) + " frames; the others are ignored");
  }
  contents.has_recorded_times = have_times;
  if (have_times) {
    AssignTimes(times, times_path, "KITTI frames", &contents.frames, &contents.warnings);
  } else {
    AssignSyntheticTimes(options.default_frame_interval_s, &contents.frames);
  }

  const std::string calib_path = ResolveIn(sequence_dir, "calib.txt");
  const char camera_digit = options.kitti_camera.back();
  if (IsRegularFile(calib_path)) {
    contents.intrinsics = ReadKittiCalibration(calib_path, camera_digit);
  } else {
    contents.warnings.push_back(calib_path + ": missing; no camera intrinsics");
  }

  const bool poses_overridden = !options.poses_file.empty();
  const std::string poses_path =
      poses_overridden ? options.poses_file : ResolveIn(ResolveIn(options.root, "poses"), options.sequence + ".txt");
  if (poses_overridden || IsRegularFile(poses_path)) {
    AttachPoses(poses_path, poses_overridden ? options.pose_format : PoseFormat::kKitti, options.csv_columns, have_times,
                options.pose_time_tolerance_s, std::string("listed by ") + (have_times ? times_path : image_dir),
                &contents);
  } else {
    contents.warnings.push_back(poses_path + ": missing; frames have no positions (KITTI publishes ground-truth poses "
                                "for sequences 00-10 only)");
  }
  return contents;
}

}  // namespace loopdetect::internal
