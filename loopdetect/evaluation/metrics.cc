#include "loopdetect/metrics.h"

#include <algorithm>
#include <optional>
#include <string>

#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

void CountFalseLoop(std::optional<double> distance_m, FalseLoopBands* bands) {
  if (!distance_m) ++bands->unknown;
  else if (*distance_m <= 6.0) ++bands->radius_to_6m;  // d > radius_m here, else a true loop
  else if (*distance_m <= 10.0) ++bands->from_6_to_10m;
  else if (*distance_m <= 25.0) ++bands->from_10_to_25m;
  else ++bands->beyond_25m;
}

}  // namespace

DetectionMetrics Evaluate(const std::vector<std::pair<int, int>>& detections, int num_frames, const GroundTruth& gt) {
  if (num_frames < 0 || num_frames > gt.num_frames()) {
    throw InvalidArgumentError("evaluate: num_frames " + std::to_string(num_frames) + " is outside 0.." +
                               std::to_string(gt.num_frames()) + " (the ground truth's frames)");
  }
  DetectionMetrics m;
  m.frames = num_frames;
  std::vector<char> detected(static_cast<std::size_t>(num_frames), 0);
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const auto [query, match] = detections[k];
    for (int f : {query, match}) {
      if (f < 0 || f >= num_frames) {
        throw InvalidArgumentError("evaluate: detection " + std::to_string(k) + " (" + std::to_string(query) + " -> " +
                                   std::to_string(match) + ") names frame " + std::to_string(f) + ", outside 0.." +
                                   std::to_string(num_frames - 1));
      }
    }
    if (!gt.IsEligible(query, match)) {
      ++m.ignored;
    } else if (gt.IsTrueLoop(query, match)) {
      ++m.tp;
      detected[static_cast<std::size_t>(std::max(query, match))] = 1;
    } else {
      ++m.fp;
      CountFalseLoop(gt.Distance(query, match), &m.fp_bands);
    }
  }
  for (int i = 0; i < num_frames; ++i) {
    if (!gt.HasTrueLoop(i)) continue;
    ++m.gt_loop_frames;
    if (!detected[static_cast<std::size_t>(i)]) ++m.fn;
  }
  m.precision = m.tp + m.fp == 0 ? 1.0 : static_cast<double>(m.tp) / (m.tp + m.fp);
  m.recall = m.gt_loop_frames == 0 ? 1.0 : static_cast<double>(m.gt_loop_frames - m.fn) / m.gt_loop_frames;
  m.f1 = m.precision + m.recall == 0.0 ? 0.0 : 2.0 * m.precision * m.recall / (m.precision + m.recall);
  return m;
}

}  // namespace loopdetect
