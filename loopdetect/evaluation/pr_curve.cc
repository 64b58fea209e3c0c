#include "loopdetect/pr_curve.h"

#include <algorithm>

namespace loopdetect {

PrSummary SummarisePr(const std::vector<PrPoint>& points) {
  PrSummary s;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const DetectionMetrics& m = points[i].metrics;
    if (m.fp == 0 && (s.best_recall_at_full_precision_index < 0 || m.recall > s.best_recall_at_full_precision)) {
      s.best_recall_at_full_precision_index = static_cast<int>(i);
      s.best_recall_at_full_precision = m.recall;
    }
    if (s.best_f1_index < 0 || m.f1 > s.best_f1) {
      s.best_f1_index = static_cast<int>(i);
      s.best_f1 = m.f1;
    }
  }
  std::vector<std::pair<double, double>> curve;  // (recall, precision)
  for (const PrPoint& p : points) curve.emplace_back(p.metrics.recall, p.metrics.precision);
  std::sort(curve.begin(), curve.end());
  // Interpolated precision: the best precision at this recall or any higher one.
  for (std::size_t i = curve.size(); i-- > 1;) curve[i - 1].second = std::max(curve[i - 1].second, curve[i].second);
  double previous_recall = 0.0;
  for (const auto& [recall, precision] : curve) {
    s.area_under_curve += (recall - previous_recall) * precision;
    previous_recall = recall;
  }
  return s;
}

}  // namespace loopdetect
