// Giving frames their times and positions from the files a dataset provides.
#pragma once

#include <string>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/pose_formats.h"

namespace loopdetect::internal {

// Frame k takes times[k]. FormatError "<times_path>: N times for M frames" when there are fewer
// times than frames; a warning is added when there are more.
void AssignTimes(const std::vector<double>& times, const std::string& times_path, const std::string& frames_what,
                 std::vector<Frame>* frames, std::vector<std::string>* warnings);

// Frame with dataset index k takes k * interval_s.
void AssignSyntheticTimes(double interval_s, std::vector<Frame>* frames);

// Frame k takes the position of samples[k]. FormatError "<path>: N poses for M frames (...)" when
// there are fewer samples than frames; a warning is added when there are more.
void AssignPositionsByOrder(const std::vector<PoseSample>& samples, const std::string& path,
                            const std::string& frames_what, std::vector<Frame>* frames,
                            std::vector<std::string>* warnings);

// Each frame takes the position at its timestamp (see DatasetOptions::pose_time_tolerance_s);
// samples must carry increasing timestamps. A warning counts the frames left without one.
void AssignPositionsByTime(const std::vector<PoseSample>& samples, const std::string& path, double tolerance_s,
                           std::vector<Frame>* frames, std::vector<std::string>* warnings);

}  // namespace loopdetect::internal
