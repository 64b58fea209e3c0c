#include "loopdetect/detector/options_record.h"

#include <map>

#include "loopdetect/core/names.h"

namespace loopdetect::internal {
namespace {

std::string Real(double v) { return ExactDecimal(v); }
std::string Bool(bool v) { return v ? "true" : "false"; }

void RecordVerification(const GeometricVerificationOptions& o, OptionRecord* r) {
  auto add = [&](const char* key, std::string value) { r->emplace_back(std::string("verification.") + key, std::move(value)); };
  add("method", ToString(o.method));
  add("max_hamming", std::to_string(o.max_hamming));
  add("ratio", Real(o.ratio));
  add("mutual", Bool(o.mutual));
  add("ransac_threshold_px", Real(o.ransac_threshold_px));
  add("ransac_confidence", Real(o.ransac_confidence));
  add("ransac_max_iterations", std::to_string(o.ransac_max_iterations));
  add("seed", std::to_string(o.seed));
  add("min_inliers", std::to_string(o.min_inliers));
  add("min_inlier_ratio", Real(o.min_inlier_ratio));
  add("estimate_pose", Bool(o.estimate_pose));
  add("pose_essential_ransacs", std::to_string(o.pose_essential_ransacs));
  add("ceres_max_iterations", std::to_string(o.ceres_max_iterations));
  add("pose_loss_scale_px", Real(o.pose_loss_scale_px));
}

}  // namespace

OptionRecord RecordOptions(const LoopDetectorOptions& o, const FeatureExtractorOptions& f,
                           const std::optional<CameraIntrinsics>& intrinsics) {
  OptionRecord r;
  auto add = [&](const char* key, std::string value) { r.emplace_back(key, std::move(value)); };
  add("detector.mode", ToString(o.mode));
  add("detector.max_loop_distance_m", Real(o.max_loop_distance_m));
  add("detector.localisation_step_frames", std::to_string(o.localisation_step_frames));
  add("detector.localisation_max_ray_error_deg", Real(o.localisation_max_ray_error_deg));
  add("detector.direct_index_levels_up", std::to_string(o.direct_index_levels_up));
  add("detector.max_db_results", std::to_string(o.max_db_results));
  add("detector.use_nss", Bool(o.use_nss));
  add("detector.min_nss_factor", Real(o.min_nss_factor));
  add("detector.alpha", Real(o.alpha));
  add("detector.dislocal_s", Real(o.dislocal_s));
  add("detector.dislocal_frames", std::to_string(o.dislocal_frames));
  add("detector.max_intragroup_gap", std::to_string(o.islands.max_intragroup_gap));
  add("detector.min_matches_per_group", std::to_string(o.islands.min_matches_per_group));
  add("detector.k", std::to_string(o.k));
  add("detector.max_distance_between_groups", std::to_string(o.max_distance_between_groups));
  add("detector.max_distance_between_queries", std::to_string(o.max_distance_between_queries));
  add("detector.verify_candidates", std::to_string(o.verify_candidates));
  add("detector.pose_walk_steps", std::to_string(o.pose_walk_steps));
  add("detector.pose_walk_cos", Real(o.pose_walk_cos));
  add("detector.pose_walk_reject", Bool(o.pose_walk_reject));
  add("detector.pose_walk_confirm_side", Bool(o.pose_walk_confirm_side));
  add("detector.pose_walk_refine_crossing", Bool(o.pose_walk_refine_crossing));
  add("detector.pose_walk_essential_ransacs", std::to_string(o.pose_walk_essential_ransacs));
  add("detector.confirm_window", std::to_string(o.confirm_window));
  RecordVerification(o.verification, &r);
  add("features.num_features", std::to_string(f.num_features));
  add("features.scale_factor", Real(f.scale_factor));
  add("features.num_levels", std::to_string(f.num_levels));
  add("features.fast_threshold", std::to_string(f.fast_threshold));
  add("features.edge_threshold", std::to_string(f.edge_threshold));
  add("features.patch_size", std::to_string(f.patch_size));
  add("features.score", f.score == OrbScore::kHarris ? "harris" : "fast");
  add("features.clahe", Bool(f.clahe));
  add("features.clahe_clip_limit", Real(f.clahe_clip_limit));
  add("features.clahe_tiles", std::to_string(f.clahe_tiles));
  if (intrinsics) {
    add("camera.fx", Real(intrinsics->fx));
    add("camera.fy", Real(intrinsics->fy));
    add("camera.cx", Real(intrinsics->cx));
    add("camera.cy", Real(intrinsics->cy));
  } else {
    add("camera", "none");
  }
  return r;
}

std::string VerificationKey(const GeometricVerificationOptions& options) {
  OptionRecord r;
  RecordVerification(options, &r);
  std::string key;
  for (const auto& [name, value] : r) key += value + "|";
  return key;
}

std::string DiffOptions(const OptionRecord& saved, const OptionRecord& given) {
  const std::map<std::string, std::string> a(saved.begin(), saved.end()), b(given.begin(), given.end());
  std::string diff;
  auto note = [&](const std::string& key, const std::string& x, const std::string& y) {
    diff += (diff.empty() ? "" : "; ") + key + ": saved " + x + ", given " + y;
  };
  for (const auto& [key, value] : a) {
    auto it = b.find(key);
    if (it == b.end()) note(key, value, "(absent)");
    else if (it->second != value) note(key, value, it->second);
  }
  for (const auto& [key, value] : b)
    if (!a.count(key)) note(key, "(absent)", value);
  return diff;
}

}  // namespace loopdetect::internal
