// Readers for trajectory and time files: KITTI poses, TUM trajectories, CSV / GPS position logs
// and one-time-per-line times files. Only positions are kept (loop ground truth needs no more).
// Every error is a FormatError or IoError whose message starts with "<file>:<line>: ".
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace loopdetect {

enum class PoseFormat {
  kKitti,  // 12 numbers per line: camera-to-world 3x4 [R|t] row-major; one line per image
  kTum,    // "t tx ty tz qx qy qz qw", '#' comments; matched to images by timestamp
  kCsv,    // delimited columns chosen by CsvColumns
};

// "kitti", "tum", "csv" (case-insensitive); InvalidArgumentError listing the valid names otherwise.
PoseFormat ParsePoseFormat(const std::string& name);
const char* PoseFormatName(PoseFormat format);

// How the position columns of a CSV / GPS file are expressed.
enum class CoordinateKind {
  kMetric,         // x, y[, z] in metres (e.g. easting, northing)
  kLatLonDegrees,  // WGS84 latitude, longitude in degrees [, altitude in metres]; converted to
                   // local east-north-up metres about the first valid fix of the file
};

// Column layout of a delimited position file. Columns are 0-based. A file whose first row has
// no number in any selected column is taken to start with a header line and that row is skipped.
struct CsvColumns {
  // Field separator; ' ' means any run of spaces and tabs.
  char delimiter = ',';
  // Lines dropped at the top of the file before rows are read ('#' lines are always dropped).
  int header_lines = 0;
  // Column holding the time in seconds; -1 = no time column: rows pair with frames by order.
  int time_column = -1;
  // kMetric: x or easting, metres. kLatLonDegrees: latitude, degrees.
  int x_column = 0;
  // kMetric: y or northing, metres. kLatLonDegrees: longitude, degrees.
  int y_column = 1;
  // kMetric: z, metres. kLatLonDegrees: altitude, metres. -1 = no such column (z = 0).
  int z_column = -1;
  CoordinateKind coordinates = CoordinateKind::kMetric;

  void Check() const;  // InvalidArgumentError listing every bad field
};

// One row of a trajectory file.
struct PoseSample {
  double timestamp_s = 0.0;       // seconds; meaningful only when has_timestamp
  bool has_timestamp = false;     // false for KITTI poses and CSV files without a time column
  bool has_position = false;      // false for CSV rows whose position is NaN (GPS drop-out)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // metres
  // Camera-to-world rotation (KITTI's 3x3 block, TUM's quaternion), unit norm; false for formats
  // without one (CSV) and for a TUM quaternion of zero norm.
  bool has_orientation = false;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  int line = 0;                   // 1-based line number in the file
};

// KITTI odometry poses: exactly 12 finite numbers per line; position = (p[3], p[7], p[11]), the
// camera centre in the world (= camera 0 at frame 0) frame; orientation = the 3x3 block (rows
// p[0..2], p[4..6], p[8..10]), re-orthonormalised through the quaternion (the files print 6-9
// digits).
std::vector<PoseSample> ReadKittiPoses(const std::string& path);
// The rotation of a camera-to-world 3x3 block as ReadKittiPoses takes it: the unit quaternion
// when the block is a rotation (orthonormal within 1e-3, determinant > 0), nothing otherwise.
std::optional<Eigen::Quaterniond> RotationOfBlock(const Eigen::Matrix3d& block);

// TUM RGB-D trajectory: "timestamp tx ty tz qx qy qz qw" (8 finite numbers; the quaternion,
// camera-to-world, is normalised),
// '#' comment lines; timestamps must increase strictly.
std::vector<PoseSample> ReadTumTrajectory(const std::string& path);

// Delimited position log. NaN positions are allowed (-> has_position false); times, when there
// is a time column, must be finite and increase strictly.
std::vector<PoseSample> ReadCsvPositions(const std::string& path, const CsvColumns& columns);

// Dispatches on `format` (`columns` is used for kCsv only).
std::vector<PoseSample> ReadPoses(const std::string& path, PoseFormat format, const CsvColumns& columns = {});

// Times file (KITTI times.txt): one finite time in seconds per line, strictly increasing.
std::vector<double> ReadTimes(const std::string& path);

}  // namespace loopdetect
