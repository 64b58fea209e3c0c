#include "tools/run_outputs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <ostream>
#include <sstream>

#include <Eigen/Core>

#include "loopdetect/core/file_util.h"
#include "tools/json_text.h"
#include "tools/plots.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

std::int64_t DatasetIndex(const Dataset& dataset, std::int64_t position) {
  return position < 0 ? -1 : dataset.frame(static_cast<std::size_t>(position)).index;
}

std::string LoopsCsv(const Dataset& dataset, const std::vector<DetectionResult>& results) {
  std::ostringstream csv;
  csv << "frame,timestamp,status,match,score,nss,inliers,candidate,expected_score,island_first,island_last,"
         "consistent_entries,matches,features,flow_px,has_pose,match_center_x,match_center_y,match_center_z,"
         "rotation_deg,rotation_qw,rotation_qx,rotation_qy,rotation_qz,localisation_views,"
         "loop_distance,path_offset,has_metric_pose,metric_tx,metric_ty,metric_tz,metric_qw,metric_qx,metric_qy,metric_qz";
  // The metric pose's covariance: its upper triangle, row by row (21 values, as a g2o edge's
  // information matrix, in DetectionResult::metric_covariance's order).
  const char* axes[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) csv << ",metric_cov_" << axes[i] << '_' << axes[j];
  csv << '\n';
  for (const DetectionResult& r : results) {
    csv << dataset.frame(r.query).index << ',' << FormatNumber("%.6f", r.timestamp_s) << ',' << ToString(r.status) << ','
        << DatasetIndex(dataset, r.status == DetectionStatus::kLoop ? r.match : -1) << ',' << FormatNumber("%.6g", r.score) << ','
        << FormatNumber("%.6g", r.nss) << ',' << r.verification.num_inliers << ',' << DatasetIndex(dataset, r.candidate) << ','
        << FormatNumber("%.6g", r.expected_score) << ',' << DatasetIndex(dataset, r.island_first) << ','
        << DatasetIndex(dataset, r.island_last) << ',' << r.consistent_entries << ',' << r.verification.num_matches << ','
        << r.num_features << ',' << FormatNumber("%.2f", r.inlier_flow_px) << ',';
    const GeometricVerificationResult& v = r.verification;
    const PoseColumns pose = LoopPoseColumns(v);
    const Eigen::Vector3d& c = pose.match_center;
    const Eigen::Vector4d& q = pose.quaternion;
    csv << (v.has_pose ? 1 : 0) << ',' << FormatNumber("%.4f", c.x()) << ',' << FormatNumber("%.4f", c.y()) << ','
        << FormatNumber("%.4f", c.z()) << ',' << FormatNumber("%.2f", pose.rotation_deg) << ',';
    csv << FormatNumber("%.6f", q[0]) << ',' << FormatNumber("%.6f", q[1]) << ',' << FormatNumber("%.6f", q[2]) << ','
        << FormatNumber("%.6f", q[3]) << ',' << r.localisation_views << ',' << FormatNumber("%.3f", r.loop_distance) << ','
        << FormatNumber("%.3f", r.path_offset) << ',' << (r.has_metric_pose ? 1 : 0) << ','
        << FormatNumber("%.4f", r.metric_translation.x()) << ',' << FormatNumber("%.4f", r.metric_translation.y()) << ','
        << FormatNumber("%.4f", r.metric_translation.z()) << ',';
    const Eigen::Quaterniond mq(r.metric_rotation);
    csv << FormatNumber("%.6f", mq.w()) << ',' << FormatNumber("%.6f", mq.x()) << ',' << FormatNumber("%.6f", mq.y()) << ','
        << FormatNumber("%.6f", mq.z());
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) csv << ',' << FormatNumber("%.6g", r.metric_covariance(i, j));
    csv << '\n';
  }
  return csv.str();
}

// Per-frame stage times: kept out of loops.csv, so that loops.csv is a function of the input,
// the configuration and the seeds alone (byte-identical across runs, thread counts, resumes).
std::string FrameTimesCsv(const Dataset& dataset, const std::vector<DetectionResult>& results) {
  std::ostringstream csv;
  csv << "frame,features_ms,transform_ms,query_ms,islands_ms,verification_ms,total_ms\n";
  for (const DetectionResult& r : results) {
    const StageTimes& t = r.times;
    csv << dataset.frame(r.query).index << ',' << FormatNumber("%.3f", t.features_ms) << ','
        << FormatNumber("%.3f", t.transform_ms) << ',' << FormatNumber("%.3f", t.query_ms) << ','
        << FormatNumber("%.3f", t.islands_ms) << ',' << FormatNumber("%.3f", t.verification_ms) << ','
        << FormatNumber("%.3f", t.total_ms) << '\n';
  }
  return csv.str();
}

std::string AngleStatsJson(const AngleErrorStats& s) {
  return "{\"count\": " + std::to_string(s.count) + ", \"median\": " + JsonNumber(s.median_deg, 4) +
         ", \"p90\": " + JsonNumber(s.p90_deg, 4) + "}";
}

std::string PoseSummaryJson(const PoseErrorSummary& s) {
  return "{\"loops\": " + std::to_string(s.loops) + ", \"loops_with_pose\": " + std::to_string(s.loops_with_pose) +
         ",\n      \"rotation_deg\": " + AngleStatsJson(s.rotation_deg) +
         ",\n      \"translation_direction_deg\": " + AngleStatsJson(s.translation_direction_deg) +
         ",\n      \"loops_with_metric_pose\": " + std::to_string(s.loops_with_metric_pose) +
         ", \"metric_rotation_deg\": " + AngleStatsJson(s.metric_rotation_deg) +
         ",\n      \"metric_translation_m\": {\"count\": " + std::to_string(s.metric_translation_m.count) +
         ", \"median\": " + JsonNumber(s.metric_translation_m.median_m, 4) + ", \"p90\": " + JsonNumber(s.metric_translation_m.p90_m, 4) +
         "},\n      \"metric_normalised_error\": {\"count\": " + std::to_string(s.metric_covariance.count) +
         ", \"median\": " + JsonNumber(s.metric_covariance.median, 4) + ", \"within_95\": " + JsonNumber(s.metric_covariance.within_95, 4) + "}}";
}

std::string MetricsJson(const DetectionMetrics& m, const LoopPoseEvaluation& poses, const std::string& source) {
  const FalseLoopBands& b = m.fp_bands;
  std::ostringstream j;
  j << "{\n  \"tp\": " << m.tp << ",\n  \"fp\": " << m.fp << ",\n  \"fn\": " << m.fn
    << ",\n  \"precision\": " << FormatNumber("%.6f", m.precision) << ",\n  \"recall\": " << FormatNumber("%.6f", m.recall)
    << ",\n  \"f1\": " << FormatNumber("%.6f", m.f1) << ",\n  \"frames\": " << m.frames
    << ",\n  \"gt_loop_frames\": " << m.gt_loop_frames << ",\n  \"ignored\": " << m.ignored
    << ",\n  \"fp_by_distance\": {\"radius_to_6m\": " << b.radius_to_6m << ", \"from_6_to_10m\": " << b.from_6_to_10m
    << ", \"from_10_to_25m\": " << b.from_10_to_25m << ", \"beyond_25m\": " << b.beyond_25m << ", \"unknown\": " << b.unknown
    << "},\n  \"pose_error\": {\n    \"true_loops\": " << PoseSummaryJson(poses.true_loops)
    << ",\n    \"all_loops\": " << PoseSummaryJson(poses.all_loops) << "\n  },\n  \"ground_truth\": " << JsonQuote(source)
    << "\n}\n";
  return j.str();
}

std::string TimingJson(const std::vector<StageSummary>& stages, std::size_t frames) {
  std::ostringstream j;
  j << "{\n  \"frames\": " << frames;
  for (const StageSummary& s : stages) {
    j << ",\n  \"" << s.name << "\": {\"median_ms\": " << FormatNumber("%.4f", s.median_ms)
      << ", \"p95_ms\": " << FormatNumber("%.4f", s.p95_ms) << ", \"mean_ms\": " << FormatNumber("%.4f", s.mean_ms) << "}";
  }
  j << "\n}\n";
  return j.str();
}

}  // namespace

PoseColumns LoopPoseColumns(const GeometricVerificationResult& v) {
  PoseColumns pose;
  if (!v.has_pose) return pose;
  // Direction of the match camera's centre in the query camera's frame (unit, monocular).
  pose.match_center = -(v.rotation.transpose() * v.translation);
  const double cos_angle = std::clamp((v.rotation.trace() - 1.0) / 2.0, -1.0, 1.0);
  pose.rotation_deg = std::acos(cos_angle) * 180.0 / 3.14159265358979323846;
  // R itself (with match_center: t = -R c), so that the pose errors can be recomputed from
  // loops.csv and the poses; w >= 0 picks one of the two quaternions of R.
  const Eigen::Quaterniond rq = Eigen::Quaterniond(v.rotation).normalized();
  pose.quaternion << rq.w(), rq.x(), rq.y(), rq.z();
  if (pose.quaternion[0] < 0) pose.quaternion = -pose.quaternion;
  return pose;
}

void RecordResult(const LoopDetector& detector, DetectionResult result, std::vector<DetectionResult>* results) {
  results->push_back(std::move(result));
  const std::size_t i = results->size() - 1;
  if (i > 0 && (*results)[i - 1].status == DetectionStatus::kPendingConfirmation)
    (*results)[i - 1].status = detector.result(static_cast<FrameId>(i - 1)).status;
}

std::optional<GroundTruth> BuildGroundTruth(const RunConfig& config, const Dataset& dataset, std::string* source) {
  if (!config.ground_truth_pairs.empty()) {
    *source = "pairs file " + config.ground_truth_pairs;
    return GroundTruth::FromPairs(LoadGroundTruthPairs(config.ground_truth_pairs), dataset.frames(), config.ground_truth.min_gap_s);
  }
  if (!dataset.has_positions()) return std::nullopt;
  *source = "poses: radius " + FormatNumber("%g", config.ground_truth.radius_m) + " m, min gap " +
            FormatNumber("%g", config.ground_truth.min_gap_s) + " s, min travel " +
            FormatNumber("%g", config.ground_truth.min_travel_m) + " m";
  return GroundTruth::FromPositions(dataset.frames(), config.ground_truth);
}

std::vector<std::pair<int, int>> DetectedPairs(const std::vector<DetectionResult>& results) {
  std::vector<std::pair<int, int>> pairs;
  for (const DetectionResult& r : results)
    if (r.status == DetectionStatus::kLoop) pairs.emplace_back(static_cast<int>(r.query), static_cast<int>(r.match));
  return pairs;
}

std::vector<LoopRelativePose> LoopPoses(const std::vector<DetectionResult>& results) {
  std::vector<LoopRelativePose> loops;
  for (const DetectionResult& r : results) {
    if (r.status != DetectionStatus::kLoop) continue;
    const GeometricVerificationResult& v = r.verification;
    loops.push_back({static_cast<int>(r.query), static_cast<int>(r.match), v.has_pose, v.rotation, v.translation,
                     r.has_metric_pose, r.metric_rotation, r.metric_translation, r.metric_covariance});
  }
  return loops;
}

std::vector<std::pair<std::string, int>> FalseLoopBandCounts(const FalseLoopBands& bands, double radius_m) {
  return {{FormatNumber("%g", radius_m) + "-6 m", bands.radius_to_6m},
          {"6-10 m", bands.from_6_to_10m},
          {"10-25 m", bands.from_10_to_25m},
          {"> 25 m", bands.beyond_25m},
          {"unknown", bands.unknown}};
}

std::vector<StageSummary> SummariseStages(const std::vector<DetectionResult>& results) {
  const std::vector<std::pair<std::string, double StageTimes::*>> stages = {
      {"features", &StageTimes::features_ms},   {"transform", &StageTimes::transform_ms},
      {"query", &StageTimes::query_ms},         {"islands_temporal", &StageTimes::islands_ms},
      {"verification", &StageTimes::verification_ms}, {"total", &StageTimes::total_ms}};
  std::vector<StageSummary> out;
  for (const auto& [name, field] : stages) {
    std::vector<double> v;
    for (const DetectionResult& r : results) v.push_back(r.times.*field);
    StageSummary s{name, 0, 0, 0};
    if (!v.empty()) {
      std::sort(v.begin(), v.end());
      s.median_ms = v[v.size() / 2];
      s.p95_ms = v[std::min(v.size() - 1, v.size() * 95 / 100)];
      double sum = 0;
      for (double x : v) sum += x;
      s.mean_ms = sum / static_cast<double>(v.size());
    }
    out.push_back(s);
  }
  return out;
}

void WritePerFrameOutputs(const std::string& out_dir, const Dataset& dataset, const std::vector<DetectionResult>& results) {
  internal::WriteFileAtomically(out_dir + "/loops.csv", LoopsCsv(dataset, results));
  internal::WriteFileAtomically(out_dir + "/frame_times.csv", FrameTimesCsv(dataset, results));
}

RunOutputs WriteRunOutputs(const std::string& out_dir, const RunConfig& config, const Dataset& dataset,
                           const std::vector<DetectionResult>& results) {
  RunOutputs outputs;
  WritePerFrameOutputs(out_dir, dataset, results);
  internal::WriteFileAtomically(out_dir + "/config.yaml", ConfigToYaml(config));
  outputs.stages = SummariseStages(results);
  internal::WriteFileAtomically(out_dir + "/timing.json", TimingJson(outputs.stages, results.size()));
  const std::optional<GroundTruth> gt = BuildGroundTruth(config, dataset, &outputs.ground_truth_source);
  if (gt) {
    outputs.metrics = Evaluate(DetectedPairs(results), static_cast<int>(results.size()), *gt);
    outputs.pose_errors = EvaluateLoopPoses(LoopPoses(results), dataset.frames(), *gt);
    internal::WriteFileAtomically(out_dir + "/metrics.json",
                                  MetricsJson(*outputs.metrics, *outputs.pose_errors, outputs.ground_truth_source));
  }
  std::string title = "loops along " + std::filesystem::path(config.dataset.root).filename().string();
  if (outputs.metrics)
    title += ": precision " + FormatNumber("%.3f", outputs.metrics->precision) + ", recall " +
             FormatNumber("%.3f", outputs.metrics->recall);
  WriteTrajectoryPlot(out_dir + "/trajectory.png", title, dataset, results, gt);
  return outputs;
}

void PrintRunSummary(std::ostream& out, const RunConfig& config, const Dataset& dataset,
                     const std::vector<DetectionResult>& results, const RunOutputs& outputs, double wall_s) {
  std::map<std::string, int> statuses;
  for (const DetectionResult& r : results) ++statuses[ToString(r.status)];
  out << "loopdetect run: " << results.size() << " frames of " << config.dataset.root << " ("
      << DatasetTypeName(config.dataset.type) << ") in " << FormatNumber("%.1f", wall_s) << " s\n";
  out << "  alpha " << config.detector.alpha << ", k " << config.detector.k << ", min inliers "
      << config.detector.verification.min_inliers << ", verify candidates " << config.detector.verify_candidates << "\n";
  out << "  statuses:";
  for (const auto& [name, count] : statuses) out << " " << name << "=" << count;
  out << "\n";
  if (outputs.metrics) {
    const DetectionMetrics& m = *outputs.metrics;
    out << "  ground truth: " << outputs.ground_truth_source << "; " << m.gt_loop_frames << " frames with a true loop\n";
    out << "  TP " << m.tp << "  FP " << m.fp << "  FN " << m.fn << "  ignored " << m.ignored << "\n";
    out << "  precision " << FormatNumber("%.4f", m.precision) << "  recall " << FormatNumber("%.4f", m.recall) << "  F1 "
        << FormatNumber("%.4f", m.f1) << "\n";
    out << "  FP by distance:";
    for (const auto& [band, count] : FalseLoopBandCounts(m.fp_bands, config.ground_truth.radius_m)) out << "  " << band << " " << count;
    out << "\n";
    auto pose_line = [&out](const char* name, const PoseErrorSummary& s) {
      out << "  pose error of " << name << ": " << s.loops_with_pose << " of " << s.loops << " with a pose; rotation over "
          << s.rotation_deg.count << ": median " << FormatNumber("%.2f", s.rotation_deg.median_deg) << ", p90 "
          << FormatNumber("%.2f", s.rotation_deg.p90_deg) << " deg; translation direction over "
          << s.translation_direction_deg.count << ": median " << FormatNumber("%.2f", s.translation_direction_deg.median_deg)
          << ", p90 " << FormatNumber("%.2f", s.translation_direction_deg.p90_deg) << " deg\n";
      if (s.loops_with_metric_pose == 0) return;
      out << "    metric pose (odometry scale): " << s.loops_with_metric_pose << " loops; rotation over "
          << s.metric_rotation_deg.count << ": median " << FormatNumber("%.2f", s.metric_rotation_deg.median_deg) << ", p90 "
          << FormatNumber("%.2f", s.metric_rotation_deg.p90_deg) << " deg; translation error median "
          << FormatNumber("%.2f", s.metric_translation_m.median_m) << ", p90 " << FormatNumber("%.2f", s.metric_translation_m.p90_m)
          << " m\n";
    };
    pose_line("TP loops", outputs.pose_errors->true_loops);
    pose_line("all loops", outputs.pose_errors->all_loops);
  } else {
    out << "  no ground truth (the dataset has no positions and no pairs file was given)\n";
  }
  out << "  per-frame ms (median / p95):";
  for (const StageSummary& s : outputs.stages)
    out << " " << s.name << " " << FormatNumber("%.2f", s.median_ms) << "/" << FormatNumber("%.2f", s.p95_ms);
  out << "\n";
  (void)dataset;
}

}  // namespace loopdetect::cli
