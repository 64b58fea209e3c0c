// Frames built from a trajectory file alone, without images: what the ground truth needs
// (times and positions) for comparing it with published pair lists. Frame k is line k of the
// file (Frame::index = k), the numbering published ground-truth matrices use.
#pragma once

#include <string>
#include <vector>

#include "loopdetect/dataset.h"

namespace loopdetect {

// KITTI odometry poses (12 numbers per line; position = camera centre). Times: one per line of
// `times_path` (KITTI times.txt; strictly increasing, exactly one per pose: FormatError naming
// the times file otherwise), or k * frame_interval_s when `times_path` is empty. IoError /
// FormatError naming the file and line for unreadable or malformed files; InvalidArgumentError
// when frame_interval_s is not > 0.
std::vector<Frame> ReadKittiTrajectoryFrames(const std::string& poses_path, const std::string& times_path = "",
                                             double frame_interval_s = 0.1);

// New College ImageCollectionCoordinates.txt: "NNNN.jpg easting northing" per line, the images
// 0001.jpg, 0002.jpg, ... in order (a gap or another order is a FormatError naming the line).
// Frame k = image k+1 (left and right interleaved, as the published matrices count them), at
// k * frame_interval_s (New College images carry no time; the dataset reader does the same);
// NaN rows give frames without a position. Frame::image_path is the image name.
std::vector<Frame> ReadNewCollegeCoordinateFrames(const std::string& path, double frame_interval_s = 0.1);

}  // namespace loopdetect
