// Image sequences with per-frame timestamps and (when the dataset has them) positions: KITTI
// odometry, New College (Cummins & Newman 2008), St. Lucia (Glover et al. 2010), a folder of
// images, a video file. Frames are listed at Open(); images are decoded only in LoadImage().
//
// Layouts read (ROOT = DatasetOptions::root):
//  kitti       ROOT/sequences/NN/image_0/000000.png ...   (image folder: kitti_camera)
//              ROOT/sequences/NN/times.txt                one time (s) per line = one frame per line
//              ROOT/sequences/NN/calib.txt                "P0: 12 numbers" -> fx, fy, cx, cy
//              ROOT/poses/NN.txt                          optional (published for 00-10 only)
//  newcollege  ROOT/Images/0001.jpg ... or ROOT/0001.jpg ...   left and right images interleaved:
//              odd numbers = left camera, even = right (0001 left, 0002 right, ...)
//              ROOT/ImageCollectionCoordinates.txt        "NNNN.jpg easting northing", NaN allowed
//  stlucia     ROOT/webcam_video.avi, or ROOT/frames/ with one image per frame
//              ROOT/fGPS.txt                              one "latitude,longitude" row per frame
//  folder      ROOT/*.png|jpg|... in natural name order (img2 before img10), optional poses and
//              times files
//  video       ROOT is the video file
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "loopdetect/camera.h"
#include "loopdetect/odometry_simulation.h"
#include "loopdetect/pose_formats.h"

namespace loopdetect {

struct Frame {
  // Number of the frame in the dataset's own full sequence, 0-based: KITTI image number, New
  // College image number - 1 (0001.jpg -> 0, as the published ground-truth matrices count),
  // video frame number, position in the sorted folder. Kept through start/stride/side filters,
  // so it is what external ground-truth pair lists refer to.
  int index = 0;
  double timestamp_s = 0.0;  // seconds; strictly increasing along the frame list
  // Image file; for videos "<video path>#<frame number>".
  std::string image_path;
  bool has_position = false;
  // Metres, world frame: KITTI camera centre (translation column of the camera-to-world pose),
  // New College (easting, northing, 0), GPS fixes as local east-north-up about the first fix.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  // Camera-to-world rotation of the ground-truth pose (KITTI poses, TUM trajectories; CSV and GPS
  // have none): what the relative pose of a detected loop is scored against.
  bool has_orientation = false;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  // Odometry (DatasetOptions::odometry_file, or simulated from the true pose with
  // simulate_odometry): what a SLAM system would know of the frame's pose. Drifting, but locally
  // metric; in the odometry's own world frame, which need not be the ground truth's. Nothing
  // else in a Frame is derived from it, nor it from them (but by the explicit simulation).
  bool has_odometry = false;
  // Camera centre, metres, odometry world frame.
  Eigen::Vector3d odometry_position = Eigen::Vector3d::Zero();
  // Camera-to-world rotation, odometry world frame.
  Eigen::Quaterniond odometry_orientation = Eigen::Quaterniond::Identity();
};

enum class DatasetType { kKitti, kNewCollege, kStLucia, kFolder, kVideo };

// "kitti", "newcollege", "stlucia", "folder", "video" (case-insensitive); InvalidArgumentError
// listing the valid names otherwise.
DatasetType ParseDatasetType(const std::string& name);
const char* DatasetTypeName(DatasetType type);

// Which New College camera to use.
enum class CameraSide { kBoth, kLeft, kRight };

// "both", "left", "right" (case-insensitive).
CameraSide ParseCameraSide(const std::string& name);
const char* CameraSideName(CameraSide side);

struct DatasetOptions {
  DatasetType type = DatasetType::kFolder;
  // Dataset location (see the layouts above); for kVideo the video file itself.
  std::string root;

  // --- KITTI -------------------------------------------------------------------------------
  // Sequence folder name under ROOT/sequences/ (digits, e.g. "05").
  std::string sequence = "05";
  // Image folder inside the sequence: image_0 / image_1 (grey), image_2 / image_3 (colour).
  // Its digit selects the projection matrix P<digit> of calib.txt for the intrinsics.
  std::string kitti_camera = "image_0";

  // --- New College -------------------------------------------------------------------------
  CameraSide newcollege_side = CameraSide::kBoth;
  // GPS file, relative to ROOT unless absolute; empty = read no positions.
  std::string newcollege_coordinates_file = "ImageCollectionCoordinates.txt";

  // --- St. Lucia ---------------------------------------------------------------------------
  // Video, relative to ROOT unless absolute; used when it exists.
  std::string stlucia_video = "webcam_video.avi";
  // Folder of extracted frames (natural name order), relative to ROOT unless absolute; used
  // when the video does not exist.
  std::string stlucia_frames_folder = "frames";
  // GPS file, relative to ROOT unless absolute; empty = read no positions.
  std::string stlucia_gps_file = "fGPS.txt";
  // Layout of the GPS file. The default reads the published fGPS.txt: "latitude,longitude", one
  // row per video frame, no time column. (Its latitudes are printed without the southern sign;
  // that mirrors north-south but leaves every distance, hence the ground truth, unchanged.)
  CsvColumns stlucia_gps_columns = {/*delimiter=*/',', /*header_lines=*/0, /*time_column=*/-1, /*x_column=*/0,
                                    /*y_column=*/1, /*z_column=*/-1, CoordinateKind::kLatLonDegrees};

  // --- folder (and overrides) -------------------------------------------------------------
  // Image file extensions accepted in a folder, case-insensitive, with the dot.
  std::vector<std::string> image_extensions = {".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff"};
  // Folder: take each image's time (s) from its file name stem (TUM RGB-D "1305031102.175304.png");
  // images are then ordered by that time.
  bool timestamps_from_filenames = false;
  // Poses / positions file, used as given (relative to the working directory). Folder: optional
  // ground truth. KITTI: replaces ROOT/poses/NN.txt.
  std::string poses_file;
  // Format of poses_file. KITTI and CSV without a time column: line k belongs to frame k (by
  // order; fewer poses than frames is an error). TUM and CSV with a time column: by timestamp
  // (needs real image times: a times file, KITTI times.txt or timestamps_from_filenames), each
  // frame taking the position interpolated as described at pose_time_tolerance_s.
  PoseFormat pose_format = PoseFormat::kKitti;
  // Columns of poses_file when pose_format is kCsv. Default: "time,x,y,z" in metres.
  CsvColumns csv_columns = {/*delimiter=*/',', /*header_lines=*/0, /*time_column=*/0, /*x_column=*/1,
                            /*y_column=*/2, /*z_column=*/3, CoordinateKind::kMetric};
  // Times file (one time in s per line, line k = frame k), used as given. Folder: image times.
  // KITTI: replaces ROOT/sequences/NN/times.txt.
  std::string times_file;
  // Timestamp association: a frame at time t takes the position linearly interpolated between
  // the samples just before and just after t when both lie within this many seconds of t,
  // otherwise the nearer of them when it lies within it, otherwise no position. Seconds.
  double pose_time_tolerance_s = 0.05;

  // --- odometry (every dataset type) ------------------------------------------------------
  // Odometry poses file, used as given (relative to the working directory); empty = none. Read
  // for the frames' odometry only, never for the ground truth. kKitti: 12 numbers (camera-to-
  // world 3x4) per line, pose k = the dataset's frame with Frame::index k (its full frame
  // order, so start / stride / the New College side select among them); fewer poses than the
  // dataset's last frame index + 1, a malformed line or a 3x3 block that is no rotation is a
  // FormatError naming the file and line. kTum: matched by timestamp as poses_file is (needs real
  // frame times; a frame without a pose within pose_time_tolerance_s gets no odometry, with a
  // warning); a zero quaternion is an error. kCsv is refused (no orientation).
  std::string odometry_file;
  PoseFormat odometry_format = PoseFormat::kKitti;
  // Without odometry_file: give the frames odometry simulated from their true poses (those with
  // a position and an orientation: KITTI poses, TUM trajectories), see odometry_simulation.h.
  // Simulated over the dataset's full frame order before the selection, so that frame k's
  // odometry does not depend on start / stride and equals what `loopdetect odometry simulate`
  // writes for the same poses and options. Setting both is an InvalidArgumentError.
  bool simulate_odometry = false;
  OdometrySimulationOptions odometry_simulation;

  // --- all datasets ------------------------------------------------------------------------
  // Time between frames when the dataset has no times (folder without times, New College, whose
  // images are triggered by distance, every 1.5 m, and carry no time; St. Lucia frames folder;
  // video without usable timestamps): frame k gets k * this. Seconds.
  double default_frame_interval_s = 0.1;
  // Missing, empty, undecodable-header or truncated (PNG, JPEG) images, all found by Open()
  // without decoding: true = a warning and the frame is dropped; false = IoError naming the file.
  bool skip_unreadable_frames = false;
  // LoadImage() returns 8-bit grey (true) or the image as stored (false).
  bool grayscale = true;
  // Pinhole intrinsics in pixels; when valid (fx, fy > 0) they replace whatever the dataset
  // provides (KITTI calib.txt) and give intrinsics to datasets that have none. All zero = unset.
  CameraIntrinsics intrinsics;
  // Frame selection, applied to the dataset's frame list (after the New College side filter)
  // before unreadable frames are dropped: frames start, start + stride, ... at most max_frames.
  int start = 0;       // first frame, 0-based position in the list
  int stride = 1;      // >= 1
  int max_frames = 0;  // 0 = no limit

  void Check() const;  // InvalidArgumentError listing every bad field
};

namespace internal {
class VideoSource;
}

class Dataset {
 public:
  // Lists the frames and reads times, positions, odometry and calibration. IoError for missing files or
  // folders, FormatError for malformed content (file and line named), InvalidArgumentError for
  // bad options. Video: the file is read through once to count frames and get their times.
  static Dataset Open(const DatasetOptions& options);

  std::size_t size() const { return frames_.size(); }
  const Frame& frame(std::size_t i) const;  // InvalidArgumentError when i >= size()
  const std::vector<Frame>& frames() const { return frames_; }
  // Camera intrinsics of the images, when known.
  std::optional<CameraIntrinsics> intrinsics() const { return intrinsics_; }
  // True when at least one frame has a position (pose-derived ground truth is possible).
  bool has_positions() const;
  // Things the caller may want to report: skipped frames, files partly used, missing optional
  // files. The library itself never prints.
  const std::vector<std::string>& warnings() const { return warnings_; }
  const DatasetOptions& options() const { return options_; }

  // Decodes frame i (grey unless options.grayscale is false). IoError "<file>: <problem> (dataset
  // frame N)" when it is missing, truncated or cannot be decoded (it may have changed since Open). Video: sequential calls read on without seeking; copies of a
  // Dataset share one open capture, guarded by a mutex. Thread-safe.
  cv::Mat LoadImage(std::size_t i) const;

 private:
  DatasetOptions options_;
  std::vector<Frame> frames_;
  std::optional<CameraIntrinsics> intrinsics_;
  std::vector<std::string> warnings_;
  std::shared_ptr<internal::VideoSource> video_;  // set for video-backed datasets
};

}  // namespace loopdetect
