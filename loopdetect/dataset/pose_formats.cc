#include "loopdetect/pose_formats.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/geodetic.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

using internal::AtLine;
using internal::FieldAsDouble;
using internal::FormatNumber;
using internal::TextRow;

void ExpectFieldCount(const std::string& path, const TextRow& row, std::size_t count, const char* what) {
  if (row.fields.size() != count) {
    throw FormatError(AtLine(path, row.line,
                             "expected " + std::to_string(count) + " numbers (" + what + "), found " +
                                 std::to_string(row.fields.size())));
  }
}

// Times must increase strictly from row to row; `previous` carries the last (time, line).
void CheckIncreasing(const std::string& path, int line, double time, std::optional<std::pair<double, int>>* previous) {
  if (*previous && !(time > (*previous)->first)) {
    throw FormatError(AtLine(path, line,
                             "time " + FormatNumber(time) + " s is not after " + FormatNumber((*previous)->first) +
                                 " s on line " + std::to_string((*previous)->second) + "; times must increase"));
  }
  *previous = std::make_pair(time, line);
}

}  // namespace

PoseFormat ParsePoseFormat(const std::string& name) {
  const std::string n = internal::ToLower(name);
  if (n == "kitti") return PoseFormat::kKitti;
  if (n == "tum") return PoseFormat::kTum;
  if (n == "csv") return PoseFormat::kCsv;
  throw InvalidArgumentError("unknown pose format '" + name + "' (expected kitti, tum or csv)");
}

const char* PoseFormatName(PoseFormat format) {
  switch (format) {
    case PoseFormat::kKitti: return "kitti";
    case PoseFormat::kTum: return "tum";
    case PoseFormat::kCsv: return "csv";
  }
  return "unknown";
}

void CsvColumns::Check() const {
  std::string errors;
  if (delimiter == '\n' || delimiter == '\r' || delimiter == '#' || delimiter == '\0') {
    errors += " delimiter must not be a line break, '#' or NUL;";
  }
  if (header_lines < 0) errors += " header_lines must be >= 0 (got " + std::to_string(header_lines) + ");";
  if (time_column < -1) errors += " time_column must be >= 0, or -1 for none (got " + std::to_string(time_column) + ");";
  if (x_column < 0) errors += " x_column must be >= 0 (got " + std::to_string(x_column) + ");";
  if (y_column < 0) errors += " y_column must be >= 0 (got " + std::to_string(y_column) + ");";
  if (z_column < -1) errors += " z_column must be >= 0, or -1 for none (got " + std::to_string(z_column) + ");";
  std::vector<int> used = {x_column, y_column};
  if (time_column >= 0) used.push_back(time_column);
  if (z_column >= 0) used.push_back(z_column);
  std::sort(used.begin(), used.end());
  if (std::adjacent_find(used.begin(), used.end()) != used.end()) {
    errors += " time_column, x_column, y_column and z_column must name different columns;";
  }
  if (!errors.empty()) throw InvalidArgumentError("invalid CSV columns:" + errors);
}

std::optional<Eigen::Quaterniond> RotationOfBlock(const Eigen::Matrix3d& block) {
  if (!((block * block.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-3 && block.determinant() > 0.0))
    return std::nullopt;
  return Eigen::Quaterniond(block).normalized();
}

std::vector<PoseSample> ReadKittiPoses(const std::string& path) {
  std::vector<PoseSample> samples;
  for (const TextRow& row : internal::ReadTextRows(path, ' ')) {
    ExpectFieldCount(path, row, 12, "a 3x4 camera-to-world pose, row-major");
    double m[12];
    for (int k = 0; k < 12; ++k) m[k] = FieldAsDouble(path, row, k, "pose entry");
    PoseSample sample;
    sample.has_position = true;
    sample.position = {m[3], m[7], m[11]};
    Eigen::Matrix3d rotation;
    rotation << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
    // A block that is no rotation (e.g. all zero, as some tools write for "unknown") gives none.
    const std::optional<Eigen::Quaterniond> orientation = RotationOfBlock(rotation);
    sample.has_orientation = orientation.has_value();
    if (orientation) sample.orientation = *orientation;
    sample.line = row.line;
    samples.push_back(sample);
  }
  return samples;
}

std::vector<PoseSample> ReadTumTrajectory(const std::string& path) {
  std::vector<PoseSample> samples;
  std::optional<std::pair<double, int>> previous;
  for (const TextRow& row : internal::ReadTextRows(path, ' ')) {
    ExpectFieldCount(path, row, 8, "timestamp tx ty tz qx qy qz qw");
    PoseSample sample;
    sample.timestamp_s = FieldAsDouble(path, row, 0, "timestamp");
    sample.has_timestamp = true;
    sample.position = {FieldAsDouble(path, row, 1, "tx"), FieldAsDouble(path, row, 2, "ty"),
                       FieldAsDouble(path, row, 3, "tz")};
    double q[4];
    for (int k = 4; k < 8; ++k) q[k - 4] = FieldAsDouble(path, row, k, "quaternion entry");
    sample.orientation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
    sample.has_orientation = sample.orientation.norm() > 1e-9;
    if (sample.has_orientation) sample.orientation.normalize(); else sample.orientation.setIdentity();
    sample.has_position = true;
    sample.line = row.line;
    CheckIncreasing(path, row.line, sample.timestamp_s, &previous);
    samples.push_back(sample);
  }
  return samples;
}

std::vector<PoseSample> ReadCsvPositions(const std::string& path, const CsvColumns& columns) {
  columns.Check();
  std::vector<TextRow> rows = internal::ReadTextRows(path, columns.delimiter, columns.header_lines);
  // A first row with no number in any selected column is a header ("time,x,y,z").
  if (!rows.empty()) {
    bool any_number = false;
    double ignored = 0.0;
    for (int c : {columns.time_column, columns.x_column, columns.y_column, columns.z_column}) {
      if (c >= 0 && static_cast<std::size_t>(c) < rows.front().fields.size() &&
          internal::ParseDouble(rows.front().fields[static_cast<std::size_t>(c)], &ignored)) {
        any_number = true;
      }
    }
    if (!any_number) rows.erase(rows.begin());
  }
  const bool lat_lon = columns.coordinates == CoordinateKind::kLatLonDegrees;
  std::optional<internal::LocalTangentPlane> plane;
  std::optional<std::pair<double, int>> previous;
  std::vector<PoseSample> samples;
  samples.reserve(rows.size());
  for (const TextRow& row : rows) {
    PoseSample sample;
    sample.line = row.line;
    if (columns.time_column >= 0) {
      sample.timestamp_s = FieldAsDouble(path, row, columns.time_column, "time");
      sample.has_timestamp = true;
      CheckIncreasing(path, row.line, sample.timestamp_s, &previous);
    }
    const double x = FieldAsDouble(path, row, columns.x_column, lat_lon ? "latitude" : "x", true);
    const double y = FieldAsDouble(path, row, columns.y_column, lat_lon ? "longitude" : "y", true);
    const double z = columns.z_column >= 0 ? FieldAsDouble(path, row, columns.z_column, lat_lon ? "altitude" : "z", true) : 0.0;
    sample.has_position = !std::isnan(x) && !std::isnan(y) && !std::isnan(z);
    if (sample.has_position && lat_lon) {
      if (std::abs(x) > 90.0) {
        throw FormatError(AtLine(path, row.line, "latitude " + FormatNumber(x) + " is outside [-90, 90] degrees"));
      }
      if (std::abs(y) > 180.0) {
        throw FormatError(AtLine(path, row.line, "longitude " + FormatNumber(y) + " is outside [-180, 180] degrees"));
      }
      if (!plane) plane.emplace(x, y, z);
      sample.position = plane->ToEnu(x, y, z);
    } else if (sample.has_position) {
      sample.position = {x, y, z};
    }
    samples.push_back(sample);
  }
  return samples;
}

std::vector<PoseSample> ReadPoses(const std::string& path, PoseFormat format, const CsvColumns& columns) {
  switch (format) {
    case PoseFormat::kKitti: return ReadKittiPoses(path);
    case PoseFormat::kTum: return ReadTumTrajectory(path);
    case PoseFormat::kCsv: return ReadCsvPositions(path, columns);
  }
  throw InvalidArgumentError(path + ": unknown pose format");
}

std::vector<double> ReadTimes(const std::string& path) {
  std::vector<double> times;
  std::optional<std::pair<double, int>> previous;
  for (const TextRow& row : internal::ReadTextRows(path, ' ')) {
    ExpectFieldCount(path, row, 1, "one time in seconds per line");
    const double t = FieldAsDouble(path, row, 0, "time");
    CheckIncreasing(path, row.line, t, &previous);
    times.push_back(t);
  }
  return times;
}

}  // namespace loopdetect
