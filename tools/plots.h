// PNG figures drawn with OpenCV: the trajectory with its loops, and a precision/recall curve.
#pragma once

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

}  // namespace loopdetect::cli
