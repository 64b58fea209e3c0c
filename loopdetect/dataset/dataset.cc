#include "loopdetect/dataset.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/readers.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/dataset/video_source.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/image_file.h"

namespace loopdetect {
namespace {

constexpr int kMaxSkipWarnings = 20;  // individual "skipped" warnings before a summary line

bool AllDigits(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

std::vector<Frame> SelectFrames(const std::vector<Frame>& all, const DatasetOptions& options) {
  if (static_cast<std::size_t>(options.start) >= all.size()) {
    throw InvalidArgumentError("start " + std::to_string(options.start) + " is past the last frame of " + options.root +
                               " (" + std::to_string(all.size()) + " frames)");
  }
  std::vector<Frame> selected;
  for (std::size_t k = static_cast<std::size_t>(options.start); k < all.size(); k += static_cast<std::size_t>(options.stride)) {
    if (options.max_frames > 0 && selected.size() >= static_cast<std::size_t>(options.max_frames)) break;
    selected.push_back(all[k]);
  }
  return selected;
}

}  // namespace

DatasetType ParseDatasetType(const std::string& name) {
  const std::string n = internal::ToLower(name);
  if (n == "kitti") return DatasetType::kKitti;
  if (n == "newcollege") return DatasetType::kNewCollege;
  if (n == "stlucia") return DatasetType::kStLucia;
  if (n == "folder") return DatasetType::kFolder;
  if (n == "video") return DatasetType::kVideo;
  throw InvalidArgumentError("unknown dataset type '" + name + "' (expected kitti, newcollege, stlucia, folder or video)");
}

const char* DatasetTypeName(DatasetType type) {
  switch (type) {
    case DatasetType::kKitti: return "kitti";
    case DatasetType::kNewCollege: return "newcollege";
    case DatasetType::kStLucia: return "stlucia";
    case DatasetType::kFolder: return "folder";
    case DatasetType::kVideo: return "video";
  }
  return "unknown";
}

CameraSide ParseCameraSide(const std::string& name) {
  const std::string n = internal::ToLower(name);
  if (n == "both") return CameraSide::kBoth;
  if (n == "left") return CameraSide::kLeft;
  if (n == "right") return CameraSide::kRight;
  throw InvalidArgumentError("unknown camera side '" + name + "' (expected both, left or right)");
}

const char* CameraSideName(CameraSide side) {
  switch (side) {
    case CameraSide::kBoth: return "both";
    case CameraSide::kLeft: return "left";
    case CameraSide::kRight: return "right";
  }
  return "unknown";
}

void DatasetOptions::Check() const {
  std::string errors;
  if (root.empty()) errors += " root is empty;";
  if (type == DatasetType::kKitti) {
    if (!AllDigits(sequence)) errors += " sequence must be digits like \"05\" (got \"" + sequence + "\");";
    if (kitti_camera.size() != 7 || kitti_camera.compare(0, 6, "image_") != 0 || kitti_camera[6] < '0' ||
        kitti_camera[6] > '3') {
      errors += " kitti_camera must be image_0, image_1, image_2 or image_3 (got \"" + kitti_camera + "\");";
    }
  }
  if (image_extensions.empty()) errors += " image_extensions is empty;";
  for (const std::string& e : image_extensions) {
    if (e.size() < 2 || e.front() != '.') errors += " image extension \"" + e + "\" must start with a dot, like \".png\";";
  }
  if (!(default_frame_interval_s > 0.0) || !std::isfinite(default_frame_interval_s)) {
    errors += " default_frame_interval_s must be > 0 s (got " + internal::FormatNumber(default_frame_interval_s) + ");";
  }
  if (!(pose_time_tolerance_s >= 0.0) || !std::isfinite(pose_time_tolerance_s)) {
    errors += " pose_time_tolerance_s must be >= 0 s (got " + internal::FormatNumber(pose_time_tolerance_s) + ");";
  }
  if (start < 0) errors += " start must be >= 0 (got " + std::to_string(start) + ");";
  if (stride < 1) errors += " stride must be >= 1 (got " + std::to_string(stride) + ");";
  if (max_frames < 0) errors += " max_frames must be >= 0, 0 = all (got " + std::to_string(max_frames) + ");";
  const bool intrinsics_unset = intrinsics.fx == 0.0 && intrinsics.fy == 0.0 && intrinsics.cx == 0.0 && intrinsics.cy == 0.0;
  const bool intrinsics_finite = std::isfinite(intrinsics.fx) && std::isfinite(intrinsics.fy) &&
                                 std::isfinite(intrinsics.cx) && std::isfinite(intrinsics.cy);
  if (!intrinsics_unset && (!intrinsics.valid() || !intrinsics_finite)) {
    errors += " intrinsics must be all zero (unset) or have finite fx, fy > 0 pixels;";
  }
  try {
    csv_columns.Check();
  } catch (const InvalidArgumentError& e) {
    errors += std::string(" csv_columns: ") + e.what() + ";";
  }
  try {
    stlucia_gps_columns.Check();
  } catch (const InvalidArgumentError& e) {
    errors += std::string(" stlucia_gps_columns: ") + e.what() + ";";
  }
  const bool uses_pose_and_times_files = type == DatasetType::kKitti || type == DatasetType::kFolder;
  if (!uses_pose_and_times_files && !poses_file.empty()) {
    errors += std::string(" poses_file is read for kitti and folder datasets only, not ") + DatasetTypeName(type) + ";";
  }
  if (!uses_pose_and_times_files && !times_file.empty()) {
    errors += std::string(" times_file is read for kitti and folder datasets only, not ") + DatasetTypeName(type) + ";";
  }
  if (odometry_format == PoseFormat::kCsv) {
    errors += " odometry_format must be kitti or tum (CSV files carry no orientation);";
  }
  if (!odometry_file.empty() && simulate_odometry) {
    errors += " odometry_file and simulate_odometry (odometry.simulate) both give the frames odometry (set only one);";
  }
  try {
    odometry_simulation.Check();
  } catch (const InvalidArgumentError& e) {
    errors += std::string(" odometry_simulation: ") + e.what() + ";";
  }
  if (type == DatasetType::kFolder) {
    if (timestamps_from_filenames && !times_file.empty()) {
      errors += " timestamps_from_filenames and times_file both give image times; choose one;";
    }
    const bool by_time = pose_format == PoseFormat::kTum || (pose_format == PoseFormat::kCsv && csv_columns.time_column >= 0);
    if (!poses_file.empty() && by_time && times_file.empty() && !timestamps_from_filenames) {
      errors += std::string(" ") + PoseFormatName(pose_format) +
                " poses are matched to images by timestamp, which needs times_file or timestamps_from_filenames;";
    }
  }
  if (!errors.empty()) throw InvalidArgumentError("invalid dataset options:" + errors);
}

Dataset Dataset::Open(const DatasetOptions& options) {
  options.Check();
  internal::DatasetContents contents;
  switch (options.type) {
    case DatasetType::kKitti: contents = internal::ReadKitti(options); break;
    case DatasetType::kNewCollege: contents = internal::ReadNewCollege(options); break;
    case DatasetType::kStLucia: contents = internal::ReadStLucia(options); break;
    case DatasetType::kFolder: contents = internal::ReadImageFolder(options); break;
    case DatasetType::kVideo: contents = internal::ReadVideo(options); break;
  }

  // Before the selection: odometry pose k is the dataset's frame k, whatever start / stride pick.
  if (!options.odometry_file.empty()) {
    internal::AttachOdometry(options.odometry_file, options.odometry_format, options.pose_time_tolerance_s, &contents);
  } else if (options.simulate_odometry) {
    internal::SimulateFrameOdometry(options.odometry_simulation, &contents.frames);
  }

  Dataset dataset;
  dataset.options_ = options;
  dataset.warnings_ = std::move(contents.warnings);
  std::vector<Frame> selected = SelectFrames(contents.frames, options);
  if (contents.video_path.empty()) {
    int skipped = 0;
    for (Frame& f : selected) {
      const std::string problem = internal::ImageFileProblem(f.image_path);
      if (problem.empty()) {
        dataset.frames_.push_back(std::move(f));
        continue;
      }
      const std::string message = f.image_path + ": " + problem + " (dataset frame " + std::to_string(f.index) + ")";
      if (!options.skip_unreadable_frames) throw IoError(message);
      if (++skipped <= kMaxSkipWarnings) dataset.warnings_.push_back(message + "; frame skipped");
    }
    if (skipped > kMaxSkipWarnings) {
      dataset.warnings_.push_back(std::to_string(skipped) + " unreadable frames skipped in all (" +
                                  std::to_string(skipped - kMaxSkipWarnings) + " not listed above)");
    }
    if (dataset.frames_.empty()) {
      throw IoError(options.root + ": no readable frame (" + std::to_string(skipped) + " unreadable images skipped)");
    }
  } else {
    dataset.frames_ = std::move(selected);
    dataset.video_ = std::make_shared<internal::VideoSource>(contents.video_path, options.grayscale);
  }
  dataset.intrinsics_ = contents.intrinsics;
  if (options.intrinsics.valid()) dataset.intrinsics_ = options.intrinsics;
  return dataset;
}

const Frame& Dataset::frame(std::size_t i) const {
  if (i >= frames_.size()) {
    throw InvalidArgumentError("frame " + std::to_string(i) + " is out of range (dataset " + options_.root + " has " +
                               std::to_string(frames_.size()) + " frames)");
  }
  return frames_[i];
}

bool Dataset::has_positions() const {
  for (const Frame& f : frames_) {
    if (f.has_position) return true;
  }
  return false;
}

cv::Mat Dataset::LoadImage(std::size_t i) const {
  const Frame& f = frame(i);
  if (video_) return video_->Read(f.index);
  // Checked again (the file may have changed since Open), before OpenCV could log about it.
  return internal::ReadImageFile(f.image_path, options_.grayscale ? cv::IMREAD_GRAYSCALE : cv::IMREAD_UNCHANGED,
                                 " (dataset frame " + std::to_string(f.index) + ")");
}

}  // namespace loopdetect
