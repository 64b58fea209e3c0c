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

// Frame with Frame::index k takes the odometry of samples[k] (the file's k-th pose). FormatError
// "<path>:<line>: ..." when the file ends before the frames' largest index or a sample has no
// orientation (a 3x3 block that is no rotation); a warning when there are more samples.
void AssignOdometryByIndex(const std::vector<PoseSample>& samples, const std::string& path, std::vector<Frame>* frames,
                           std::vector<std::string>* warnings);

// Each frame takes the odometry at its timestamp, interpolated as AssignPositionsByTime does
// (slerp for the orientation); a frame without a sample within tolerance_s gets none (a warning
// counts them). FormatError "<path>:<line>: ..." for a sample without orientation.
void AssignOdometryByTime(const std::vector<PoseSample>& samples, const std::string& path, double tolerance_s,
                          std::vector<Frame>* frames, std::vector<std::string>* warnings);

// Frames with a true position and orientation take odometry simulated from those poses, in
// frame order (frames without one get none); InvalidArgumentError when no frame has both.
void SimulateFrameOdometry(const OdometrySimulationOptions& options, std::vector<Frame>* frames);

}  // namespace loopdetect::internal
