#include "loopdetect/pr_curve.h"

#include <gtest/gtest.h>

namespace loopdetect {
namespace {

PrPoint Point(const std::string& setting, int tp, int fp, int gt) {
  PrPoint p;
  p.setting = setting;
  p.metrics.tp = tp;
  p.metrics.fp = fp;
  p.metrics.gt_loop_frames = gt;
  p.metrics.fn = gt - tp;
  p.metrics.precision = tp + fp ? static_cast<double>(tp) / (tp + fp) : 1.0;
  p.metrics.recall = static_cast<double>(tp) / gt;
  const double pr = p.metrics.precision + p.metrics.recall;
  p.metrics.f1 = pr > 0 ? 2 * p.metrics.precision * p.metrics.recall / pr : 0.0;
  return p;
}

TEST(PrCurve, SummaryOfAHandMadeTableMatchesHandComputedValues) {
  // alpha:        0.2          0.3          0.4          0.5
  // tp/fp (gt 100) 90/30        80/5         60/0         40/0
  const std::vector<PrPoint> table = {Point("a=0.2", 90, 30, 100), Point("a=0.3", 80, 5, 100), Point("a=0.4", 60, 0, 100),
                                      Point("a=0.5", 40, 0, 100)};
  const PrSummary s = SummarisePr(table);
  EXPECT_EQ(s.best_recall_at_full_precision_index, 2);
  EXPECT_DOUBLE_EQ(s.best_recall_at_full_precision, 0.6);
  // F1: 0.2 -> 2*.75*.9/1.65 = 0.8182; 0.3 -> 2*(80/85)*.8/(80/85+.8) = 0.8649; 0.4 -> .75; 0.5 -> .5714
  EXPECT_EQ(s.best_f1_index, 1);
  EXPECT_NEAR(s.best_f1, 2 * (80.0 / 85) * 0.8 / (80.0 / 85 + 0.8), 1e-12);
  // Area: recall steps 0->.4 at p 1, .4->.6 at 1, .6->.8 at 80/85, .8->.9 at .75
  EXPECT_NEAR(s.area_under_curve, 0.4 + 0.2 + 0.2 * 80.0 / 85 + 0.1 * 0.75, 1e-12);
}

TEST(PrCurve, SweepWithFalsePositivesEverywhereHasNoFullPrecisionSetting) {
  const PrSummary s = SummarisePr({Point("x", 10, 1, 20), Point("y", 15, 3, 20)});
  EXPECT_EQ(s.best_recall_at_full_precision_index, -1);
  EXPECT_EQ(SummarisePr({}).best_f1_index, -1);
}

TEST(PrCurve, InterpolationUsesTheBestPrecisionAtHigherRecall) {
  // A point with lower precision at lower recall is lifted to the later, better precision.
  const PrSummary s = SummarisePr({Point("low", 50, 50, 100), Point("high", 80, 20, 100)});
  EXPECT_NEAR(s.area_under_curve, 0.8 * 0.8, 1e-12);
}

}  // namespace
}  // namespace loopdetect
