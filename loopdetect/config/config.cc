#include "loopdetect/config.h"

#include "loopdetect/descriptor_set.h"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>
#include <sstream>

namespace loopdetect {
namespace {

// One configuration key bound to one field: parse from text, print as text.
struct Binding {
  std::string key;
  std::function<void(RunConfig&, const std::string&)> set;  // throws InvalidArgumentError
  std::function<std::string(const RunConfig&)> get;
};

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

long long ParseInteger(const std::string& text) {
  long long v = 0;
  const std::string t = Trim(text);
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size() || t.empty()) throw InvalidArgumentError("expected an integer, got '" + text + "'");
  return v;
}

double ParseReal(const std::string& text) {
  const std::string t = Trim(text);
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v)) throw InvalidArgumentError("expected a finite number, got '" + text + "'");
  return v;
}

bool ParseBool(const std::string& text) {
  const std::string t = Trim(text);
  if (t == "true" || t == "yes" || t == "on" || t == "1" || t == "True") return true;
  if (t == "false" || t == "no" || t == "off" || t == "0" || t == "False") return false;
  throw InvalidArgumentError("expected true or false, got '" + text + "'");
}

std::string FormatReal(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

template <typename T>
Binding BindInt(const std::string& key, T RunConfig::*section, int T::*field) {
  return {key,
          [=](RunConfig& c, const std::string& v) {
            const long long x = ParseInteger(v);
            if (x < INT32_MIN || x > INT32_MAX) throw InvalidArgumentError("integer out of range: " + v);
            (c.*section).*field = static_cast<int>(x);
          },
          [=](const RunConfig& c) { return std::to_string((c.*section).*field); }};
}

template <typename T, typename F>
Binding BindNumber(const std::string& key, T RunConfig::*section, F T::*field) {
  return {key, [=](RunConfig& c, const std::string& v) { (c.*section).*field = static_cast<F>(ParseReal(v)); },
          [=](const RunConfig& c) { return FormatReal(static_cast<double>((c.*section).*field)); }};
}

template <typename T>
Binding BindBool(const std::string& key, T RunConfig::*section, bool T::*field) {
  return {key, [=](RunConfig& c, const std::string& v) { (c.*section).*field = ParseBool(v); },
          [=](const RunConfig& c) { return std::string((c.*section).*field ? "true" : "false"); }};
}

template <typename T>
Binding BindString(const std::string& key, T RunConfig::*section, std::string T::*field) {
  return {key, [=](RunConfig& c, const std::string& v) { (c.*section).*field = v; },
          [=](const RunConfig& c) { return (c.*section).*field; }};
}

// Fields of nested options (index.hbst.max_leaf_size): `ref` names the field of a configuration.
void ParseInto(const std::string& v, int* out) {
  const long long x = ParseInteger(v);
  if (x < INT32_MIN || x > INT32_MAX) throw InvalidArgumentError("integer out of range: " + v);
  *out = static_cast<int>(x);
}
void ParseInto(const std::string& v, double* out) { *out = ParseReal(v); }
// bool overloads kept so that a bool field never binds to the int ones (none is bound today).
[[maybe_unused]] void ParseInto(const std::string& v, bool* out) { *out = ParseBool(v); }
void ParseInto(const std::string& v, std::string* out) { *out = v; }
void ParseInto(const std::string& v, std::uint64_t* out) {
  const long long x = ParseInteger(v);
  if (x < 0) throw InvalidArgumentError("expected an integer >= 0, got '" + v + "'");
  *out = static_cast<std::uint64_t>(x);
}
std::string FormatValue(int v) { return std::to_string(v); }
std::string FormatValue(double v) { return FormatReal(v); }
[[maybe_unused]] std::string FormatValue(bool v) { return v ? "true" : "false"; }
std::string FormatValue(const std::string& v) { return v; }
std::string FormatValue(std::uint64_t v) { return std::to_string(v); }

template <typename F>
Binding BindField(const std::string& key, F& (*ref)(RunConfig&)) {
  return {key, [=](RunConfig& c, const std::string& v) { ParseInto(v, &ref(c)); },
          [=](const RunConfig& c) { return FormatValue(ref(const_cast<RunConfig&>(c))); }};
}

// Generic accessor-based binding for nested fields and enums.
Binding Bind(const std::string& key, std::function<void(RunConfig&, const std::string&)> set,
             std::function<std::string(const RunConfig&)> get) {
  return {key, std::move(set), std::move(get)};
}

std::vector<Binding> MakeBindings() {
  using D = DatasetOptions;
  using F = FeatureExtractorOptions;
  using L = LoopDetectorOptions;
  using G = GroundTruthOptions;
  std::vector<Binding> b;
  // dataset
  b.push_back(Bind("dataset.type", [](RunConfig& c, const std::string& v) { c.dataset.type = ParseDatasetType(Trim(v)); },
                   [](const RunConfig& c) { return std::string(DatasetTypeName(c.dataset.type)); }));
  b.push_back(BindString("dataset.root", &RunConfig::dataset, &D::root));
  b.push_back(BindString("dataset.sequence", &RunConfig::dataset, &D::sequence));
  b.push_back(BindString("dataset.kitti_camera", &RunConfig::dataset, &D::kitti_camera));
  b.push_back(Bind("dataset.newcollege_side",
                   [](RunConfig& c, const std::string& v) { c.dataset.newcollege_side = ParseCameraSide(Trim(v)); },
                   [](const RunConfig& c) { return std::string(CameraSideName(c.dataset.newcollege_side)); }));
  b.push_back(BindString("dataset.newcollege_coordinates_file", &RunConfig::dataset, &D::newcollege_coordinates_file));
  b.push_back(BindString("dataset.stlucia_video", &RunConfig::dataset, &D::stlucia_video));
  b.push_back(BindString("dataset.stlucia_frames_folder", &RunConfig::dataset, &D::stlucia_frames_folder));
  b.push_back(BindString("dataset.stlucia_gps_file", &RunConfig::dataset, &D::stlucia_gps_file));
  auto gps_column = [&](const std::string& name, int CsvColumns::*field) {
    b.push_back(Bind("dataset.stlucia_gps_" + name,
                     [field](RunConfig& c, const std::string& v) { c.dataset.stlucia_gps_columns.*field = static_cast<int>(ParseInteger(v)); },
                     [field](const RunConfig& c) { return std::to_string(c.dataset.stlucia_gps_columns.*field); }));
    b.push_back(Bind("dataset.csv_" + name,
                     [field](RunConfig& c, const std::string& v) { c.dataset.csv_columns.*field = static_cast<int>(ParseInteger(v)); },
                     [field](const RunConfig& c) { return std::to_string(c.dataset.csv_columns.*field); }));
  };
  gps_column("header_lines", &CsvColumns::header_lines);
  gps_column("time_column", &CsvColumns::time_column);
  gps_column("x_column", &CsvColumns::x_column);
  gps_column("y_column", &CsvColumns::y_column);
  gps_column("z_column", &CsvColumns::z_column);
  b.push_back(BindString("dataset.poses_file", &RunConfig::dataset, &D::poses_file));
  b.push_back(Bind("dataset.pose_format", [](RunConfig& c, const std::string& v) { c.dataset.pose_format = ParsePoseFormat(Trim(v)); },
                   [](const RunConfig& c) { return std::string(PoseFormatName(c.dataset.pose_format)); }));
  b.push_back(BindString("dataset.times_file", &RunConfig::dataset, &D::times_file));
  b.push_back(BindBool("dataset.timestamps_from_filenames", &RunConfig::dataset, &D::timestamps_from_filenames));
  b.push_back(BindNumber("dataset.pose_time_tolerance_s", &RunConfig::dataset, &D::pose_time_tolerance_s));
  b.push_back(BindNumber("dataset.default_frame_interval_s", &RunConfig::dataset, &D::default_frame_interval_s));
  b.push_back(BindBool("dataset.skip_unreadable_frames", &RunConfig::dataset, &D::skip_unreadable_frames));
  b.push_back(BindInt("dataset.start", &RunConfig::dataset, &D::start));
  b.push_back(BindInt("dataset.stride", &RunConfig::dataset, &D::stride));
  b.push_back(BindInt("dataset.max_frames", &RunConfig::dataset, &D::max_frames));
  auto intrinsic = [&](const std::string& name, double CameraIntrinsics::*field) {
    b.push_back(Bind("dataset.intrinsics_" + name,
                     [field](RunConfig& c, const std::string& v) { c.dataset.intrinsics.*field = ParseReal(v); },
                     [field](const RunConfig& c) { return FormatReal(c.dataset.intrinsics.*field); }));
  };
  intrinsic("fx", &CameraIntrinsics::fx);
  intrinsic("fy", &CameraIntrinsics::fy);
  intrinsic("cx", &CameraIntrinsics::cx);
  intrinsic("cy", &CameraIntrinsics::cy);
  b.push_back(BindString("dataset.odometry_file", &RunConfig::dataset, &D::odometry_file));
  b.push_back(Bind("dataset.odometry_format",
                   [](RunConfig& c, const std::string& v) { c.dataset.odometry_format = ParsePoseFormat(Trim(v)); },
                   [](const RunConfig& c) { return std::string(PoseFormatName(c.dataset.odometry_format)); }));
  // odometry: simulated from the dataset's true poses (DatasetOptions::simulate_odometry)
  b.push_back(BindBool("odometry.simulate", &RunConfig::dataset, &D::simulate_odometry));
  b.push_back(Bind("odometry.seed", [](RunConfig& c, const std::string& v) {
                     const long long s = ParseInteger(v);
                     if (s < 0) throw InvalidArgumentError("seed must be >= 0");
                     c.dataset.odometry_simulation.seed = static_cast<std::uint64_t>(s); },
                   [](const RunConfig& c) { return std::to_string(c.dataset.odometry_simulation.seed); }));
  auto odometry_real = [&](const std::string& name, double OdometrySimulationOptions::*field) {
    b.push_back(Bind("odometry." + name,
                     [field](RunConfig& c, const std::string& v) { c.dataset.odometry_simulation.*field = ParseReal(v); },
                     [field](const RunConfig& c) { return FormatReal(c.dataset.odometry_simulation.*field); }));
  };
  odometry_real("scale_error", &OdometrySimulationOptions::scale_error);
  odometry_real("heading_drift_deg_per_m", &OdometrySimulationOptions::heading_drift_deg_per_m);
  odometry_real("heading_noise_deg_per_sqrt_m", &OdometrySimulationOptions::heading_noise_deg_per_sqrt_m);
  odometry_real("translation_noise_m_per_sqrt_m", &OdometrySimulationOptions::translation_noise_m_per_sqrt_m);
  // features
  b.push_back(Bind("features.type", [](RunConfig& c, const std::string& v) { c.feature_type = ToString(ParseFeatureType(Trim(v))); },
                   [](const RunConfig& c) { return c.feature_type; }));
  b.push_back(Bind("features.model", [](RunConfig& c, const std::string& v) { c.feature_model = v; },
                   [](const RunConfig& c) { return c.feature_model; }));
  b.push_back(BindInt("features.num_features", &RunConfig::features, &F::num_features));
  b.push_back(BindNumber("features.scale_factor", &RunConfig::features, &F::scale_factor));
  b.push_back(BindInt("features.num_levels", &RunConfig::features, &F::num_levels));
  b.push_back(BindInt("features.fast_threshold", &RunConfig::features, &F::fast_threshold));
  b.push_back(BindInt("features.edge_threshold", &RunConfig::features, &F::edge_threshold));
  b.push_back(BindInt("features.patch_size", &RunConfig::features, &F::patch_size));
  b.push_back(Bind("features.score",
                   [](RunConfig& c, const std::string& v) {
                     const std::string t = Trim(v);
                     if (t == "harris") c.features.score = OrbScore::kHarris;
                     else if (t == "fast") c.features.score = OrbScore::kFast;
                     else throw InvalidArgumentError("expected harris or fast, got '" + v + "'");
                   },
                   [](const RunConfig& c) { return std::string(c.features.score == OrbScore::kHarris ? "harris" : "fast"); }));
  b.push_back(BindBool("features.clahe", &RunConfig::features, &F::clahe));
  b.push_back(BindNumber("features.clahe_clip_limit", &RunConfig::features, &F::clahe_clip_limit));
  b.push_back(BindInt("features.clahe_tiles", &RunConfig::features, &F::clahe_tiles));
  // vocabulary
  b.push_back(BindString("vocabulary.file", &RunConfig::vocabulary, &VocabularyConfig::file));
  b.push_back(BindInt("vocabulary.train_step", &RunConfig::vocabulary, &VocabularyConfig::train_step));
  b.push_back(Bind("vocabulary.k", [](RunConfig& c, const std::string& v) { c.vocabulary.train.branching = static_cast<int>(ParseInteger(v)); },
                   [](const RunConfig& c) { return std::to_string(c.vocabulary.train.branching); }));
  b.push_back(Bind("vocabulary.levels", [](RunConfig& c, const std::string& v) { c.vocabulary.train.levels = static_cast<int>(ParseInteger(v)); },
                   [](const RunConfig& c) { return std::to_string(c.vocabulary.train.levels); }));
  b.push_back(Bind("vocabulary.weighting", [](RunConfig& c, const std::string& v) { c.vocabulary.train.weighting = ParseWeighting(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.vocabulary.train.weighting); }));
  b.push_back(Bind("vocabulary.scoring", [](RunConfig& c, const std::string& v) { c.vocabulary.train.scoring = ParseScoring(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.vocabulary.train.scoring); }));
  b.push_back(Bind("vocabulary.seed", [](RunConfig& c, const std::string& v) {
                     const long long s = ParseInteger(v);
                     if (s < 0) throw InvalidArgumentError("seed must be >= 0");
                     c.vocabulary.train.seed = static_cast<std::uint64_t>(s); },
                   [](const RunConfig& c) { return std::to_string(c.vocabulary.train.seed); }));
  b.push_back(Bind("vocabulary.max_iterations",
                   [](RunConfig& c, const std::string& v) { c.vocabulary.train.max_iterations = static_cast<int>(ParseInteger(v)); },
                   [](const RunConfig& c) { return std::to_string(c.vocabulary.train.max_iterations); }));
  // index
  b.push_back(Bind("index.method", [](RunConfig& c, const std::string& v) { c.index.method = ParseIndexMethod(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.index.method); }));
  b.push_back(BindField<int>("index.hashbow.bits", [](RunConfig& c) -> int& { return c.index.hashbow.bits; }));
  b.push_back(Bind("index.hashbow.bit_selection",
                   [](RunConfig& c, const std::string& v) { c.index.hashbow.bit_selection = ParseHashBowBitSelection(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.index.hashbow.bit_selection); }));
  b.push_back(BindField<std::uint64_t>("index.hashbow.seed", [](RunConfig& c) -> std::uint64_t& { return c.index.hashbow.seed; }));
  b.push_back(BindField<std::string>("index.hashbow.bits_file", [](RunConfig& c) -> std::string& { return c.index.hashbow.bits_file; }));
  b.push_back(BindField<int>("index.hashbow.num_tables", [](RunConfig& c) -> int& { return c.index.hashbow.num_tables; }));
  b.push_back(Bind("index.hashbow.scoring", [](RunConfig& c, const std::string& v) { c.index.hashbow.scoring = ParseScoring(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.index.hashbow.scoring); }));
  b.push_back(Bind("index.hashbow.weighting",
                   [](RunConfig& c, const std::string& v) { c.index.hashbow.weighting = ParseWeighting(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.index.hashbow.weighting); }));
  b.push_back(BindField<int>("index.hashbow.group_bits", [](RunConfig& c) -> int& { return c.index.hashbow.group_bits; }));
  b.push_back(BindField<int>("index.hbst.max_leaf_size", [](RunConfig& c) -> int& { return c.index.hbst.max_leaf_size; }));
  b.push_back(BindField<int>("index.hbst.max_distance", [](RunConfig& c) -> int& { return c.index.hbst.max_distance; }));
  b.push_back(BindField<int>("index.hbst.max_depth", [](RunConfig& c) -> int& { return c.index.hbst.max_depth; }));
  b.push_back(BindField<double>("index.hbst.split_balance_tolerance",
                                [](RunConfig& c) -> double& { return c.index.hbst.split_balance_tolerance; }));
  // detector
  b.push_back(Bind("detector.mode", [](RunConfig& c, const std::string& v) { c.detector.mode = ParseDetectorMode(Trim(v)); },
                   [](const RunConfig& c) { return std::string(ToString(c.detector.mode)); }));
  b.push_back(BindNumber("detector.max_loop_distance_m", &RunConfig::detector, &L::max_loop_distance_m));
  b.push_back(BindInt("detector.localisation_step_frames", &RunConfig::detector, &L::localisation_step_frames));
  b.push_back(BindNumber("detector.localisation_max_ray_error_deg", &RunConfig::detector, &L::localisation_max_ray_error_deg));
  b.push_back(BindInt("detector.direct_index_levels_up", &RunConfig::detector, &L::direct_index_levels_up));
  b.push_back(BindInt("detector.max_db_results", &RunConfig::detector, &L::max_db_results));
  b.push_back(BindBool("detector.use_nss", &RunConfig::detector, &L::use_nss));
  b.push_back(BindNumber("detector.min_nss_factor", &RunConfig::detector, &L::min_nss_factor));
  b.push_back(BindNumber("detector.alpha", &RunConfig::detector, &L::alpha));
  b.push_back(BindNumber("detector.dislocal_s", &RunConfig::detector, &L::dislocal_s));
  b.push_back(BindInt("detector.dislocal_frames", &RunConfig::detector, &L::dislocal_frames));
  b.push_back(Bind("detector.max_intragroup_gap",
                   [](RunConfig& c, const std::string& v) { c.detector.islands.max_intragroup_gap = static_cast<int>(ParseInteger(v)); },
                   [](const RunConfig& c) { return std::to_string(c.detector.islands.max_intragroup_gap); }));
  b.push_back(Bind("detector.min_matches_per_group",
                   [](RunConfig& c, const std::string& v) { c.detector.islands.min_matches_per_group = static_cast<int>(ParseInteger(v)); },
                   [](const RunConfig& c) { return std::to_string(c.detector.islands.min_matches_per_group); }));
  b.push_back(BindInt("detector.k", &RunConfig::detector, &L::k));
  b.push_back(BindInt("detector.max_distance_between_groups", &RunConfig::detector, &L::max_distance_between_groups));
  b.push_back(BindInt("detector.max_distance_between_queries", &RunConfig::detector, &L::max_distance_between_queries));
  b.push_back(BindInt("detector.verify_candidates", &RunConfig::detector, &L::verify_candidates));
  b.push_back(BindInt("detector.pose_walk_steps", &RunConfig::detector, &L::pose_walk_steps));
  b.push_back(BindNumber("detector.pose_walk_cos", &RunConfig::detector, &L::pose_walk_cos));
  b.push_back(BindBool("detector.pose_walk_reject", &RunConfig::detector, &L::pose_walk_reject));
  b.push_back(BindBool("detector.pose_walk_confirm_side", &RunConfig::detector, &L::pose_walk_confirm_side));
  b.push_back(BindBool("detector.pose_walk_refine_crossing", &RunConfig::detector, &L::pose_walk_refine_crossing));
  b.push_back(BindInt("detector.pose_walk_essential_ransacs", &RunConfig::detector, &L::pose_walk_essential_ransacs));
  b.push_back(BindInt("detector.confirm_window", &RunConfig::detector, &L::confirm_window));
  // verification
  auto& bv = b;
  auto vint = [&](const std::string& name, int GeometricVerificationOptions::*field) {
    bv.push_back(Bind("verification." + name,
                      [field](RunConfig& c, const std::string& v) { c.detector.verification.*field = static_cast<int>(ParseInteger(v)); },
                      [field](const RunConfig& c) { return std::to_string(c.detector.verification.*field); }));
  };
  auto vreal = [&](const std::string& name, double GeometricVerificationOptions::*field) {
    bv.push_back(Bind("verification." + name, [field](RunConfig& c, const std::string& v) { c.detector.verification.*field = ParseReal(v); },
                      [field](const RunConfig& c) { return FormatReal(c.detector.verification.*field); }));
  };
  auto vbool = [&](const std::string& name, bool GeometricVerificationOptions::*field) {
    bv.push_back(Bind("verification." + name, [field](RunConfig& c, const std::string& v) { c.detector.verification.*field = ParseBool(v); },
                      [field](const RunConfig& c) { return std::string(c.detector.verification.*field ? "true" : "false"); }));
  };
  b.push_back(Bind("verification.method",
                   [](RunConfig& c, const std::string& v) { c.detector.verification.method = ParseMatchingMethod(Trim(v)); },
                   [](const RunConfig& c) { return ToString(c.detector.verification.method); }));
  vint("max_hamming", &GeometricVerificationOptions::max_hamming);
  vreal("ratio", &GeometricVerificationOptions::ratio);
  vbool("mutual", &GeometricVerificationOptions::mutual);
  vreal("ransac_threshold_px", &GeometricVerificationOptions::ransac_threshold_px);
  vreal("ransac_confidence", &GeometricVerificationOptions::ransac_confidence);
  vint("ransac_max_iterations", &GeometricVerificationOptions::ransac_max_iterations);
  b.push_back(Bind("verification.seed", [](RunConfig& c, const std::string& v) {
                     const long long s = ParseInteger(v);
                     if (s < 0) throw InvalidArgumentError("seed must be >= 0");
                     c.detector.verification.seed = static_cast<std::uint64_t>(s); },
                   [](const RunConfig& c) { return std::to_string(c.detector.verification.seed); }));
  vint("min_inliers", &GeometricVerificationOptions::min_inliers);
  vreal("min_inlier_ratio", &GeometricVerificationOptions::min_inlier_ratio);
  vint("pose_essential_ransacs", &GeometricVerificationOptions::pose_essential_ransacs);
  vbool("estimate_pose", &GeometricVerificationOptions::estimate_pose);
  vint("ceres_max_iterations", &GeometricVerificationOptions::ceres_max_iterations);
  vreal("pose_loss_scale_px", &GeometricVerificationOptions::pose_loss_scale_px);
  vint("num_threads", &GeometricVerificationOptions::num_threads);
  // ground truth
  b.push_back(BindNumber("ground_truth.radius_m", &RunConfig::ground_truth, &G::radius_m));
  b.push_back(BindNumber("ground_truth.min_gap_s", &RunConfig::ground_truth, &G::min_gap_s));
  b.push_back(BindNumber("ground_truth.min_travel_m", &RunConfig::ground_truth, &G::min_travel_m));
  b.push_back(Bind("ground_truth.pairs_file", [](RunConfig& c, const std::string& v) { c.ground_truth_pairs = v; },
                   [](const RunConfig& c) { return c.ground_truth_pairs; }));
  // run
  b.push_back(Bind("run.pipelined", [](RunConfig& c, const std::string& v) { c.pipelined = ParseBool(v); },
                   [](const RunConfig& c) { return std::string(c.pipelined ? "true" : "false"); }));
  b.push_back(Bind("run.pipeline_frames",
                   [](RunConfig& c, const std::string& v) {
                     const long long n = ParseInteger(v);
                     if (n < 1 || n > 100000) throw InvalidArgumentError("pipeline_frames must be in 1..100000, got " + v);
                     c.pipeline_frames = static_cast<int>(n);
                   },
                   [](const RunConfig& c) { return std::to_string(c.pipeline_frames); }));
  b.push_back(Bind("run.extraction_threads",
                   [](RunConfig& c, const std::string& v) {
                     const long long n = ParseInteger(v);
                     if (n < 1 || n > 64) throw InvalidArgumentError("extraction_threads must be in 1..64, got " + v);
                     c.extraction_threads = static_cast<int>(n);
                   },
                   [](const RunConfig& c) { return std::to_string(c.extraction_threads); }));
  // Threads for training the in-sequence vocabulary and extracting its features (0 = every
  // core). Like run.pipelined it changes how fast, never what: results do not depend on it.
  b.push_back(Bind("run.threads",
                   [](RunConfig& c, const std::string& v) {
                     const long long n = ParseInteger(v);
                     if (n < 0 || n > 1024) throw InvalidArgumentError("threads must be in 0..1024 (0 = every core), got " + v);
                     c.vocabulary.train.num_threads = static_cast<int>(n);
                   },
                   [](const RunConfig& c) { return std::to_string(c.vocabulary.train.num_threads); }));
  return b;
}

// Keys holding a file or folder path (relative ones are resolved against the config's folder).
bool IsPathKey(const std::string& key) {
  static const std::vector<std::string> kPathKeys = {"dataset.root", "dataset.poses_file", "dataset.times_file",
                                                     "dataset.odometry_file", "vocabulary.file", "ground_truth.pairs_file",
                                                     "index.hashbow.bits_file"};
  return std::find(kPathKeys.begin(), kPathKeys.end(), key) != kPathKeys.end();
}

const std::vector<Binding>& Bindings() {
  static const std::vector<Binding> bindings = MakeBindings();
  return bindings;
}

const Binding* FindBinding(const std::string& key) {
  for (const Binding& b : Bindings())
    if (b.key == key) return &b;
  return nullptr;
}

// Flattens a YAML mapping into "a.b" -> scalar text, collecting structural problems.
void Flatten(const YAML::Node& node, const std::string& prefix, std::vector<std::pair<std::string, std::string>>* out,
             std::vector<std::string>* problems, std::map<std::string, int>* lines) {
  for (const auto& item : node) {
    if (!item.first.IsScalar()) {  // "? [a, b]: 1": a list or mapping as a key
      problems->push_back("line " + std::to_string(item.first.Mark().line + 1) + ": " +
                          (prefix.empty() ? std::string("a key") : "a key in " + prefix) + " is not a plain name");
      continue;
    }
    const std::string name = item.first.Scalar();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const YAML::Node& value = item.second;
    (*lines)[key] = item.first.Mark().line + 1;
    if (value.IsMap()) {
      Flatten(value, key, out, problems, lines);
    } else if (value.IsScalar()) {
      out->emplace_back(key, value.Scalar());
    } else if (value.IsNull()) {
      out->emplace_back(key, "");
    } else {
      problems->push_back("line " + std::to_string((*lines)[key]) + ": " + key + ": expected a single value, not a list");
    }
  }
}

void ApplyOverrides(RunConfig* config, const std::vector<std::string>& overrides, std::vector<std::string>* problems) {
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos) {
      problems->push_back("--set " + o + ": expected key=value");
      continue;
    }
    const std::string key = Trim(o.substr(0, eq));
    const Binding* b = FindBinding(key);
    if (!b) {
      problems->push_back("--set " + key + ": unknown key");
      continue;
    }
    try {
      b->set(*config, o.substr(eq + 1));
    } catch (const InvalidArgumentError& e) {
      problems->push_back("--set " + key + ": " + e.what());
    }
  }
}

std::string JoinProblems(const std::string& source, const std::vector<std::string>& problems) {
  std::string s = source + ": " + std::to_string(problems.size()) + " configuration error" + (problems.size() == 1 ? "" : "s");
  for (const std::string& p : problems) s += "\n  " + p;
  return s;
}

// Splits an InvalidArgumentError listing "a; b; c;" into single problems.
void AddCheckProblems(const std::string& section, const std::function<void()>& check, std::vector<std::string>* problems) {
  try {
    check();
  } catch (const InvalidArgumentError& e) {
    std::string what = e.what();
    const auto colon = what.find(':');
    std::string list = colon == std::string::npos ? what : what.substr(colon + 1);
    std::stringstream parts(list);
    std::string part;
    bool any = false;
    while (std::getline(parts, part, ';')) {
      part = Trim(part);
      if (part.empty()) continue;
      problems->push_back(section + ": " + part);
      any = true;
    }
    if (!any) problems->push_back(section + ": " + what);
  }
}

}  // namespace

ConfigError::ConfigError(const std::string& source, std::vector<std::string> problems)
    : FormatError(JoinProblems(source, problems)), problems_(std::move(problems)) {}

void SetConfigValue(RunConfig* config, const std::string& key, const std::string& value, const std::string& source) {
  const Binding* b = FindBinding(key);
  if (!b) throw ConfigError(source, {key + ": unknown key"});
  try {
    b->set(*config, value);
  } catch (const InvalidArgumentError& e) {
    throw ConfigError(source, {key + ": " + e.what()});
  }
}

std::string GetConfigValue(const RunConfig& config, const std::string& key) {
  const Binding* b = FindBinding(key);
  if (!b) throw ConfigError("config", {key + ": unknown key"});
  return b->get(config);
}

std::vector<std::string> ConfigKeys() {
  std::vector<std::string> keys;
  for (const Binding& b : Bindings()) keys.push_back(b.key);
  return keys;
}

std::string ConfigToYaml(const RunConfig& config) {
  std::string out;
  std::string section;
  for (const Binding& b : Bindings()) {
    const auto dot = b.key.find('.');
    const std::string s = b.key.substr(0, dot);
    if (s != section) {
      out += s + ":\n";
      section = s;
    }
    std::string text = b.get(config);
    // A relative path holds relative to the working directory; read back from the written file
    // it would be taken relative to the file's folder. Written absolute, the YAML is a config that
    // means the same from anywhere (the round trip is what the fuzz target checks).
    if (IsPathKey(b.key) && !text.empty() && std::filesystem::path(text).is_relative()) {
      std::error_code ec;
      const std::filesystem::path absolute = std::filesystem::absolute(text, ec);
      if (!ec) text = absolute.lexically_normal().string();
    }
    YAML::Emitter value;
    // Control characters (a CR in a path) do not survive a plain scalar: quoted, they are escaped.
    const bool has_control = std::any_of(text.begin(), text.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
    if (has_control) value << YAML::DoubleQuoted;
    value << text;
    out += "  " + b.key.substr(dot + 1) + ": " + value.c_str() + "\n";
  }
  return out;
}

namespace {

void AddRangeProblems(const RunConfig& config, std::vector<std::string>* out) {
  std::vector<std::string>& problems = *out;
  AddCheckProblems("dataset", [&] {
    DatasetOptions o = config.dataset;
    o.odometry_simulation = OdometrySimulationOptions{};  // checked on its own below
    o.Check();
  }, &problems);
  AddCheckProblems("odometry", [&] { config.dataset.odometry_simulation.Check(); }, &problems);
  AddCheckProblems("features", [&] { config.features.Check(); }, &problems);
  if (config.feature_type == "onnx" && config.feature_model.empty()) problems.push_back("features.model: features.type onnx needs the model file");
  if (config.feature_type != "orb" && config.index.method != IndexMethod::kVocabularyTree)
    problems.push_back("index.method: " + ToString(config.index.method) + " indexes 256-bit ORB descriptors; features.type " +
                       config.feature_type + " needs vocabulary_tree");
  AddCheckProblems("vocabulary", [&] { config.vocabulary.train.Check(); }, &problems);
  AddCheckProblems("index", [&] { config.index.Check(); }, &problems);
  if (config.vocabulary.train_step < 1) problems.push_back("vocabulary: train_step must be >= 1");
  AddCheckProblems("detector", [&] {
    LoopDetectorOptions o = config.detector;
    o.verification = GeometricVerificationOptions{};  // checked on its own below
    o.Check();
  }, &problems);
  AddCheckProblems("verification", [&] { config.detector.verification.Check(); }, &problems);
  AddCheckProblems("ground_truth", [&] { config.ground_truth.Check(); }, &problems);
  // A vocabulary file's levels are known only once it is loaded (the CLI checks it then).
  if (config.index.method == IndexMethod::kVocabularyTree && config.vocabulary.file.empty() &&
      config.detector.direct_index_levels_up >= config.vocabulary.train.levels &&
      config.detector.direct_index_levels_up >= 0)
    problems.push_back("detector: direct_index_levels_up must be < vocabulary.levels (got " +
                       std::to_string(config.detector.direct_index_levels_up) + " levels up of a " +
                       std::to_string(config.vocabulary.train.levels) + "-level vocabulary)");
}

}  // namespace

void CheckRunConfig(const RunConfig& config, const std::string& source) {
  std::vector<std::string> problems;
  AddRangeProblems(config, &problems);
  if (!problems.empty()) throw ConfigError(source, problems);
}

RunConfig MakeRunConfig(const std::vector<std::string>& overrides, const std::string& source) {
  RunConfig config;
  std::vector<std::string> problems;
  ApplyOverrides(&config, overrides, &problems);
  AddRangeProblems(config, &problems);
  if (!problems.empty()) throw ConfigError(source, problems);
  return config;
}

RunConfig LoadRunConfig(const std::string& path, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw IoError(path + ": cannot open configuration file");
  } catch (const YAML::DeepRecursion& e) {  // yaml-cpp's message for it is "bad file"
    throw ConfigError(path, {"line " + std::to_string(e.mark.line + 1) + ": YAML syntax error: nested too deeply"});
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, {"line " + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg});
  }
  if (!root.IsMap() && !root.IsNull()) throw ConfigError(path, {"expected a mapping of sections (dataset:, detector:, ...)"});
  std::vector<std::pair<std::string, std::string>> values;
  std::vector<std::string> problems;
  std::map<std::string, int> lines;
  if (root.IsMap()) Flatten(root, "", &values, &problems, &lines);
  RunConfig config;
  // Relative paths written in a config file are relative to the file's folder, so that a config
  // works from any working directory; paths given with --set are relative to the working directory.
  const std::filesystem::path config_dir = std::filesystem::path(path).parent_path();
  for (const auto& [key, text] : values) {
    const Binding* b = FindBinding(key);
    const std::string where = "line " + std::to_string(lines[key]) + ": " + key;
    if (!b) {
      problems.push_back(where + ": unknown key");
      continue;
    }
    std::string value = text;
    if (!value.empty() && std::filesystem::path(value).is_relative() &&
        IsPathKey(key))
      value = (config_dir / value).lexically_normal().string();
    try {
      b->set(config, value);
    } catch (const InvalidArgumentError& e) {
      problems.push_back(where + ": " + e.what());
    }
  }
  // Relative dataset and vocabulary paths are taken from the working directory (documented).
  ApplyOverrides(&config, overrides, &problems);
  AddRangeProblems(config, &problems);  // values that failed to parse keep their defaults
  if (!problems.empty()) throw ConfigError(path, problems);
  return config;
}

}  // namespace loopdetect
