// PNG figures drawn with OpenCV: the trajectory with its loops, and a precision/recall curve.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/pr_curve.h"
#include "tools/benchmark_outputs.h"

namespace loopdetect::cli {

// The trajectory seen from above (x-z for KITTI's camera frame, x-y for GPS), detected loops as
// green (TP) / red (FP) links between the two frames, ignored detections grey, and the frames
// that have a true loop but no TP marked as missed. Written atomically as PNG.
void WriteTrajectoryPlot(const std::string& path, const std::string& title, const Dataset& dataset,
                         const std::vector<DetectionResult>& results, const std::optional<GroundTruth>& gt);

// Precision (y) against recall (x), one labelled point per setting, joined in sweep order.
void WritePrPlot(const std::string& path, const std::string& title, const std::vector<PrPoint>& points,
                 const std::vector<std::string>& labels);

// `loopdetect benchmark`: recall@K curves, one panel per dataset, one curve per (method,
// features) cell that ran.
void WriteRecallAtKPlot(const std::string& path, const std::vector<BenchmarkRow>& rows);
// `loopdetect benchmark`: mAP against the mean query time per query (log scale), one point per
// cell that ran, coloured by method, labelled with the dataset.
void WriteTimeVsAccuracyPlot(const std::string& path, const std::vector<BenchmarkRow>& rows);

// A trajectory for WriteTopViewPlot: positions (metres) drawn as a polyline in `colour` (BGR).
struct PlotPath {
  std::string label;
  std::vector<Eigen::Vector3d> positions;
  std::array<int, 3> colour = {0, 0, 0};
  int thickness = 2;
};

// A link between two positions (a loop), drawn thin in `colour`.
struct PlotLink {
  Eigen::Vector3d from = Eigen::Vector3d::Zero();
  Eigen::Vector3d to = Eigen::Vector3d::Zero();
  std::array<int, 3> colour = {0, 0, 0};
};

// Several trajectories from above on common axes (x-z for KITTI's camera frame, x-y when y spans
// more than z), the links on top, a legend of the paths and `notes` (one line each). PNG, atomically.
void WriteTopViewPlot(const std::string& path, const std::string& title, const std::vector<PlotPath>& paths,
                      const std::vector<PlotLink>& links, const std::vector<std::string>& notes);

}  // namespace loopdetect::cli
