#include "tools/report.h"

#include <sstream>

#include "loopdetect/core/file_util.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

void MetricsRow(std::ostringstream& md, const std::string& name, const DetectionMetrics& m) {
  md << "| " << name << " | " << m.tp << " | " << m.fp << " | " << m.fn << " | " << FormatNumber("%.4f", m.precision) << " | "
     << FormatNumber("%.4f", m.recall) << " | " << FormatNumber("%.4f", m.f1) << " |\n";
}

void PoseErrorRow(std::ostringstream& md, const std::string& name, const PoseErrorSummary& s) {
  md << "| " << name << " | " << s.loops << " | " << s.loops_with_pose << " | " << s.rotation_deg.count << " | "
     << FormatNumber("%.2f", s.rotation_deg.median_deg) << " | " << FormatNumber("%.2f", s.rotation_deg.p90_deg) << " | "
     << s.translation_direction_deg.count << " | " << FormatNumber("%.2f", s.translation_direction_deg.median_deg) << " | "
     << FormatNumber("%.2f", s.translation_direction_deg.p90_deg) << " | " << s.loops_with_metric_pose << " | "
     << FormatNumber("%.2f", s.metric_rotation_deg.median_deg) << " / " << FormatNumber("%.2f", s.metric_rotation_deg.p90_deg)
     << " | " << FormatNumber("%.2f", s.metric_translation_m.median_m) << " / " << FormatNumber("%.2f", s.metric_translation_m.p90_m)
     << " | " << FormatNumber("%.2f", s.metric_covariance.median) << " / " << FormatNumber("%.2f", s.metric_covariance.within_95)
     << " |\n";
}

void ConfigSection(std::ostringstream& md, const RunConfig& config) {
  md << "\n## Configuration\n\n```yaml\n" << ConfigToYaml(config) << "```\n";
}

}  // namespace

void WriteRunReport(const std::string& out_dir, const RunConfig& config, const RunOutputs& outputs, std::size_t frames,
                    double wall_s) {
  std::ostringstream md;
  md << "# loopdetect run: " << config.dataset.root << "\n\n"
     << frames << " frames in " << FormatNumber("%.1f", wall_s) << " s.\n\n";
  md << "![trajectory with detected loops](trajectory.png)\n\n## Detection\n\n";
  if (outputs.metrics) {
    md << "Ground truth: " << outputs.ground_truth_source << "; " << outputs.metrics->gt_loop_frames
       << " frames have a true loop; " << outputs.metrics->ignored << " detections on non-eligible pairs ignored.\n\n";
    md << "| | TP | FP | FN | precision | recall | F1 |\n|---|---|---|---|---|---|---|\n";
    MetricsRow(md, "loopdetect", *outputs.metrics);
    // A false loop a lane beside the old path is not a wrong street: the back end needs to know which.
    const auto bands = FalseLoopBandCounts(outputs.metrics->fp_bands, config.ground_truth.radius_m);
    md << "\nFalse loops by the ground-truth distance between their frames (each band up to and including its upper "
          "edge; unknown: no positions):\n\n|";
    for (const auto& band : bands) md << " " << band.first << " |";
    md << "\n|";
    for (std::size_t k = 0; k < bands.size(); ++k) md << "---|";
    md << "\n|";
    for (const auto& band : bands) md << " " << band.second << " |";
    md << "\n";
    if (outputs.pose_errors) {
      md << "\nError of the loops' relative poses against the ground-truth poses (degrees; rotation: angle of R R_gt^T, "
            "translation: angle between the directions; the metric pose of loops localised with odometry: rotation "
            "degrees, translation error metres; its normalised error e^T C^-1 e under its covariance C, 5.35 and 0.95 "
            "within the 95 % region when C is right):\n\n"
            "| loops | count | with a pose | rotation scored | rotation median | rotation p90 | translation scored | "
            "translation median | translation p90 | with a metric pose | metric rotation median / p90 | "
            "metric translation median / p90 | normalised error median / within 95 % |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
      PoseErrorRow(md, "true positives", outputs.pose_errors->true_loops);
      PoseErrorRow(md, "all", outputs.pose_errors->all_loops);
    }
  } else {
    md << "No ground truth (no poses, no pair list).\n";
  }
  md << "\n## Time per frame (ms)\n\n| stage | median | p95 | mean |\n|---|---|---|---|\n";
  for (const StageSummary& s : outputs.stages)
    md << "| " << s.name << " | " << FormatNumber("%.3f", s.median_ms) << " | " << FormatNumber("%.3f", s.p95_ms) << " | "
       << FormatNumber("%.3f", s.mean_ms) << " |\n";
  ConfigSection(md, config);
  internal::WriteFileAtomically(out_dir + "/report.md", md.str());
}

void WriteSweepReport(const std::string& out_dir, const RunConfig& config, const std::vector<PrPoint>& points,
                      const PrSummary& summary, int shown_setting, double seconds) {
  std::ostringstream md;
  md << "# loopdetect sweep: " << config.dataset.root << "\n\n"
     << points.size() << " settings in " << FormatNumber("%.1f", seconds) << " s.\n\n";
  md << "![precision / recall](pr.png)\n\n";
  if (summary.best_recall_at_full_precision_index >= 0) {
    md << "Best recall at 100 % precision: **" << FormatNumber("%.4f", summary.best_recall_at_full_precision) << "** ("
       << points[static_cast<std::size_t>(summary.best_recall_at_full_precision_index)].setting << ").  \n";
  } else {
    md << "No setting reaches 100 % precision.  \n";
  }
  md << "Best F1: **" << FormatNumber("%.4f", summary.best_f1) << "** ("
     << points[static_cast<std::size_t>(summary.best_f1_index)].setting
     << ").  \nArea under the PR curve: " << FormatNumber("%.4f", summary.area_under_curve) << ".\n\n";
  md << "| setting | TP | FP | FN | precision | recall | F1 |\n|---|---|---|---|---|---|---|\n";
  for (const PrPoint& p : points) MetricsRow(md, p.setting, p.metrics);
  md << "\n## Loops at " << points[static_cast<std::size_t>(shown_setting)].setting << "\n\n![trajectory](trajectory.png)\n";
  ConfigSection(md, config);
  internal::WriteFileAtomically(out_dir + "/report.md", md.str());
}

}  // namespace loopdetect::cli
