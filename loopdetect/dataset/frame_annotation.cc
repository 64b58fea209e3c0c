#include "loopdetect/dataset/frame_annotation.h"

#include <algorithm>
#include <cmath>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/odometry_simulation.h"

namespace loopdetect::internal {

void AssignTimes(const std::vector<double>& times, const std::string& times_path, const std::string& frames_what,
                 std::vector<Frame>* frames, std::vector<std::string>* warnings) {
  if (times.size() < frames->size()) {
    throw FormatError(times_path + ": " + std::to_string(times.size()) + " times for " + std::to_string(frames->size()) +
                      " frames (" + frames_what + "); need one time per frame");
  }
  if (times.size() > frames->size()) {
    warnings->push_back(times_path + ": " + std::to_string(times.size()) + " times for " + std::to_string(frames->size()) +
                        " frames (" + frames_what + "); the extra times are ignored");
  }
  for (std::size_t k = 0; k < frames->size(); ++k) (*frames)[k].timestamp_s = times[k];
}

void AssignSyntheticTimes(double interval_s, std::vector<Frame>* frames) {
  for (Frame& f : *frames) f.timestamp_s = f.index * interval_s;
}

void AssignPositionsByOrder(const std::vector<PoseSample>& samples, const std::string& path,
                            const std::string& frames_what, std::vector<Frame>* frames,
                            std::vector<std::string>* warnings) {
  if (samples.size() < frames->size()) {
    throw FormatError(path + ": " + std::to_string(samples.size()) + " poses for " + std::to_string(frames->size()) +
                      " frames (" + frames_what + "); poses pair with frames by order, so every frame needs one");
  }
  if (samples.size() > frames->size()) {
    warnings->push_back(path + ": " + std::to_string(samples.size()) + " poses for " + std::to_string(frames->size()) +
                        " frames (" + frames_what + "); the extra poses are ignored");
  }
  for (std::size_t k = 0; k < frames->size(); ++k) {
    (*frames)[k].has_position = samples[k].has_position;
    (*frames)[k].position = samples[k].has_position ? samples[k].position : Eigen::Vector3d::Zero();
    (*frames)[k].has_orientation = samples[k].has_position && samples[k].has_orientation;
    (*frames)[k].orientation = (*frames)[k].has_orientation ? samples[k].orientation : Eigen::Quaterniond::Identity();
  }
}

namespace {

// A pose at a time: position and (when both neighbours have one) orientation.
struct TimedPose {
  bool found = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  bool has_orientation = false;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

// `usable` holds samples with a position, by increasing time. The sample at t, else the linear
// interpolation (slerp) of the samples just before and after t when both lie within tolerance_s,
// else the nearer one within it, else none.
TimedPose PoseAtTime(const std::vector<const PoseSample*>& usable, double t, double tolerance_s) {
  // First sample at or after t.
  const auto after = std::lower_bound(usable.begin(), usable.end(), t,
                                      [](const PoseSample* s, double time) { return s->timestamp_s < time; });
  const PoseSample* next = after != usable.end() ? *after : nullptr;
  const PoseSample* prev = after != usable.begin() ? *(after - 1) : nullptr;
  const bool next_ok = next && next->timestamp_s - t <= tolerance_s;
  const bool prev_ok = prev && t - prev->timestamp_s <= tolerance_s;
  TimedPose pose;
  auto take = [&pose](const PoseSample& s) {
    pose.found = true;
    pose.position = s.position;
    pose.has_orientation = s.has_orientation;
    if (s.has_orientation) pose.orientation = s.orientation;
  };
  if (next && next->timestamp_s == t) {
    take(*next);
  } else if (prev_ok && next_ok) {
    const double w = (t - prev->timestamp_s) / (next->timestamp_s - prev->timestamp_s);
    pose.found = true;
    pose.position = (1.0 - w) * prev->position + w * next->position;
    pose.has_orientation = prev->has_orientation && next->has_orientation;
    if (pose.has_orientation) pose.orientation = prev->orientation.slerp(w, next->orientation);
  } else if (prev_ok || next_ok) {
    take(prev_ok ? *prev : *next);
  }
  return pose;
}

// Samples with a position, checked to carry timestamps (their order is checked by the readers).
std::vector<const PoseSample*> TimedSamples(const std::vector<PoseSample>& samples, const std::string& path) {
  std::vector<const PoseSample*> usable;
  for (const PoseSample& s : samples) {
    if (!s.has_timestamp) throw InvalidArgumentError(path + ": poses without timestamps cannot be matched by time");
    if (s.has_position) usable.push_back(&s);
  }
  return usable;
}

// Odometry needs the orientation of every pose it reads.
void RequireOrientations(const std::vector<PoseSample>& samples, const std::string& path) {
  for (const PoseSample& s : samples) {
    if (!s.has_orientation) {
      throw FormatError(AtLine(path, s.line, "odometry pose without an orientation (a 3x3 block that is no rotation, or "
                                             "a zero quaternion); odometry needs the camera's orientation"));
    }
  }
}

}  // namespace

void AssignPositionsByTime(const std::vector<PoseSample>& samples, const std::string& path, double tolerance_s,
                           std::vector<Frame>* frames, std::vector<std::string>* warnings) {
  const std::vector<const PoseSample*> usable = TimedSamples(samples, path);
  int without = 0;
  for (Frame& f : *frames) {
    const TimedPose pose = PoseAtTime(usable, f.timestamp_s, tolerance_s);
    f.has_position = pose.found;
    f.position = pose.position;
    f.has_orientation = pose.found && pose.has_orientation;
    f.orientation = f.has_orientation ? pose.orientation : Eigen::Quaterniond::Identity();
    if (!pose.found) ++without;
  }
  if (without > 0) {
    warnings->push_back(path + ": " + std::to_string(without) + " of " + std::to_string(frames->size()) +
                        " frames have no pose within " + FormatNumber(tolerance_s) +
                        " s of their timestamp and get no position");
  }
}

void AssignOdometryByIndex(const std::vector<PoseSample>& samples, const std::string& path, std::vector<Frame>* frames,
                           std::vector<std::string>* warnings) {
  if (frames->empty()) return;
  int last_index = 0;
  for (const Frame& f : *frames) last_index = std::max(last_index, f.index);
  const std::size_t needed = static_cast<std::size_t>(last_index) + 1;
  if (samples.empty()) {
    throw FormatError(path + ": no odometry poses; pose k is dataset frame k, and the dataset has frames up to " +
                      std::to_string(last_index));
  }
  if (samples.size() < needed) {
    throw FormatError(AtLine(path, samples.back().line,
                             "the file ends after " + std::to_string(samples.size()) + " odometry poses (dataset frames 0.." +
                                 std::to_string(samples.size() - 1) + "), but the dataset has frames up to " +
                                 std::to_string(last_index) + "; pose k is dataset frame k, so every frame needs one"));
  }
  RequireOrientations(samples, path);
  if (samples.size() > needed) {
    warnings->push_back(path + ": " + std::to_string(samples.size()) + " odometry poses for dataset frames 0.." +
                        std::to_string(last_index) + "; the extra poses are ignored");
  }
  for (Frame& f : *frames) {
    const PoseSample& s = samples[static_cast<std::size_t>(f.index)];
    f.has_odometry = true;
    f.odometry_position = s.position;
    f.odometry_orientation = s.orientation;
  }
}

void AssignOdometryByTime(const std::vector<PoseSample>& samples, const std::string& path, double tolerance_s,
                          std::vector<Frame>* frames, std::vector<std::string>* warnings) {
  RequireOrientations(samples, path);
  const std::vector<const PoseSample*> usable = TimedSamples(samples, path);
  int without = 0;
  for (Frame& f : *frames) {
    const TimedPose pose = PoseAtTime(usable, f.timestamp_s, tolerance_s);
    f.has_odometry = pose.found;
    f.odometry_position = pose.found ? pose.position : Eigen::Vector3d::Zero();
    f.odometry_orientation = pose.found ? pose.orientation : Eigen::Quaterniond::Identity();
    if (!pose.found) ++without;
  }
  if (without > 0) {
    warnings->push_back(path + ": " + std::to_string(without) + " of " + std::to_string(frames->size()) +
                        " frames have no odometry pose within " + FormatNumber(tolerance_s) +
                        " s of their timestamp and get no odometry");
  }
}

void SimulateFrameOdometry(const OdometrySimulationOptions& options, std::vector<Frame>* frames) {
  std::vector<std::size_t> posed;
  std::vector<Eigen::Isometry3d> truth;
  for (std::size_t k = 0; k < frames->size(); ++k) {
    const Frame& f = (*frames)[k];
    if (!f.has_position || !f.has_orientation) continue;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = f.orientation.toRotationMatrix();
    pose.translation() = f.position;
    posed.push_back(k);
    truth.push_back(pose);
  }
  if (posed.empty()) {
    throw InvalidArgumentError("odometry.simulate needs the frames' true poses with orientation (KITTI poses, TUM "
                               "trajectories), but none of the " + std::to_string(frames->size()) +
                               " frames has one (CSV, GPS and New College coordinates give positions only)");
  }
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(truth, options);
  for (Frame& f : *frames) f.has_odometry = false;
  for (std::size_t i = 0; i < posed.size(); ++i) {
    Frame& f = (*frames)[posed[i]];
    f.has_odometry = true;
    f.odometry_position = odometry[i].translation();
    f.odometry_orientation = Eigen::Quaterniond(odometry[i].linear()).normalized();
  }
}

}  // namespace loopdetect::internal
