#include "loopdetect/trajectory_frames.h"

#include <cmath>
#include <cstdio>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/pose_formats.h"

namespace loopdetect {
namespace {

void CheckInterval(double frame_interval_s) {
  if (!(frame_interval_s > 0.0) || !std::isfinite(frame_interval_s)) {
    throw InvalidArgumentError("frame interval must be > 0 s (got " + internal::FormatNumber(frame_interval_s) + ")");
  }
}

// "0012.jpg" -> 12; -1 when the name is not digits + ".jpg".
int ImageNumber(const std::string& name) {
  if (name.size() < 5 || name.compare(name.size() - 4, 4, ".jpg") != 0) return -1;
  const std::string stem = name.substr(0, name.size() - 4);
  for (char c : stem) {
    if (c < '0' || c > '9') return -1;
  }
  int number = -1;
  return internal::ParseInt(stem, &number) ? number : -1;
}

}  // namespace

std::vector<Frame> ReadKittiTrajectoryFrames(const std::string& poses_path, const std::string& times_path,
                                             double frame_interval_s) {
  CheckInterval(frame_interval_s);
  const std::vector<PoseSample> samples = ReadKittiPoses(poses_path);
  std::vector<double> times;
  if (!times_path.empty()) {
    times = ReadTimes(times_path);
    if (times.size() != samples.size()) {
      throw FormatError(times_path + ": " + std::to_string(times.size()) + " times for the " + std::to_string(samples.size()) +
                        " poses of " + poses_path + "; there must be one time per pose");
    }
  }
  std::vector<Frame> frames(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    Frame& f = frames[k];
    f.index = static_cast<int>(k);
    f.timestamp_s = times.empty() ? static_cast<double>(k) * frame_interval_s : times[k];
    f.has_position = samples[k].has_position;
    f.position = samples[k].position;
  }
  return frames;
}

std::vector<Frame> ReadNewCollegeCoordinateFrames(const std::string& path, double frame_interval_s) {
  CheckInterval(frame_interval_s);
  std::vector<Frame> frames;
  for (const internal::TextRow& row : internal::ReadTextRows(path, ' ')) {
    if (row.fields.size() != 3) {
      throw FormatError(internal::AtLine(path, row.line, "expected 'NNNN.jpg easting northing', found " +
                                                             std::to_string(row.fields.size()) + " field(s)"));
    }
    const int expected = static_cast<int>(frames.size()) + 1;
    if (ImageNumber(row.fields[0]) != expected) {
      char name[32];
      std::snprintf(name, sizeof(name), "%04d.jpg", expected);
      throw FormatError(internal::AtLine(path, row.line, "expected " + std::string(name) + ", found '" + row.fields[0] +
                                                             "' (rows must list 0001.jpg, 0002.jpg, ... in order)"));
    }
    const double easting = internal::FieldAsDouble(path, row, 1, "easting", true);
    const double northing = internal::FieldAsDouble(path, row, 2, "northing", true);
    Frame f;
    f.index = expected - 1;
    f.timestamp_s = static_cast<double>(f.index) * frame_interval_s;
    f.image_path = row.fields[0];
    f.has_position = !std::isnan(easting) && !std::isnan(northing);
    if (f.has_position) f.position = {easting, northing, 0.0};
    frames.push_back(f);
  }
  return frames;
}

}  // namespace loopdetect
