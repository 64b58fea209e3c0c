// Summary of a threshold sweep: the points of a precision/recall curve and what users look for
// in it (the best recall at 100 % precision, the best F1, the area under the curve).
#pragma once

#include <string>
#include <vector>

#include "loopdetect/metrics.h"

namespace loopdetect {

struct PrPoint {
  std::string setting;  // e.g. "detector.alpha=0.3"
  DetectionMetrics metrics;
};

struct PrSummary {
  // Highest recall among settings with precision 1 (no false positive); -1 index when none.
  int best_recall_at_full_precision_index = -1;
  double best_recall_at_full_precision = 0.0;
  // Highest F1 (ties: the earlier setting); -1 only for an empty sweep.
  int best_f1_index = -1;
  double best_f1 = 0.0;
  // Area under the precision/recall curve: points sorted by recall, each recall step weighted by
  // the best precision reached at that recall or beyond (the interpolated curve, as in average
  // precision), starting from recall 0. 1 for a perfect detector.
  double area_under_curve = 0.0;
};

PrSummary SummarisePr(const std::vector<PrPoint>& points);

}  // namespace loopdetect
