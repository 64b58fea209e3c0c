#include "loopdetect/dataset/frame_annotation.h"

#include <algorithm>
#include <cmath>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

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

void AssignPositionsByTime(const std::vector<PoseSample>& samples, const std::string& path, double tolerance_s,
                           std::vector<Frame>* frames, std::vector<std::string>* warnings) {
  // Only samples with a position take part; their times increase (checked by the readers).
  std::vector<const PoseSample*> usable;
  for (const PoseSample& s : samples) {
    if (!s.has_timestamp) throw InvalidArgumentError(path + ": poses without timestamps cannot be matched by time");
    if (s.has_position) usable.push_back(&s);
  }
  int without = 0;
  for (Frame& f : *frames) {
    const double t = f.timestamp_s;
    // First sample at or after t.
    const auto after = std::lower_bound(usable.begin(), usable.end(), t,
                                        [](const PoseSample* s, double time) { return s->timestamp_s < time; });
    const PoseSample* next = after != usable.end() ? *after : nullptr;
    const PoseSample* prev = after != usable.begin() ? *(after - 1) : nullptr;
    const bool next_ok = next && next->timestamp_s - t <= tolerance_s;
    const bool prev_ok = prev && t - prev->timestamp_s <= tolerance_s;
    f.has_position = true;
    f.has_orientation = false;
    f.orientation.setIdentity();
    auto take = [&f](const PoseSample& s) {
      f.position = s.position;
      f.has_orientation = s.has_orientation;
      if (s.has_orientation) f.orientation = s.orientation;
    };
    if (next && next->timestamp_s == t) {
      take(*next);
    } else if (prev_ok && next_ok) {
      const double w = (t - prev->timestamp_s) / (next->timestamp_s - prev->timestamp_s);
      f.position = (1.0 - w) * prev->position + w * next->position;
      f.has_orientation = prev->has_orientation && next->has_orientation;
      if (f.has_orientation) f.orientation = prev->orientation.slerp(w, next->orientation);
    } else if (prev_ok || next_ok) {
      take(prev_ok ? *prev : *next);
    } else {
      f.has_position = false;
      f.position = Eigen::Vector3d::Zero();
      ++without;
    }
  }
  if (without > 0) {
    warnings->push_back(path + ": " + std::to_string(without) + " of " + std::to_string(frames->size()) +
                        " frames have no pose within " + FormatNumber(tolerance_s) +
                        " s of their timestamp and get no position");
  }
}

}  // namespace loopdetect::internal
