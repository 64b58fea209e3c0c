// loopdetect posegraph: runs the detector as `run` does, then closes the loops in a pose graph
// (pose_graph.h) over drifting odometry and measures the trajectory before and after
// (trajectory_error.h). Writes OUT/posegraph.json and OUT/posegraph.png next to run's outputs.
#include <cmath>
#include <iostream>
#include <sstream>

#include "loopdetect/config.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/random.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/pose_graph.h"
#include "loopdetect/trajectory_error.h"
#include "tools/commands.h"
#include "tools/common_run_options.h"
#include "tools/json_text.h"
#include "tools/plots.h"
#include "tools/run_outputs.h"
#include "tools/run_setup.h"

namespace loopdetect::cli {
namespace {

struct PosegraphArgs {
  CommonRunArguments common;
  std::string out;
  std::string cache;
  int inject_false_loops = 0;
  std::uint64_t false_loop_seed = 0;
  double false_loop_min_distance_m = 50.0;
  double rpe_delta_m = 100.0;
  std::string loss = "cauchy";
  PoseGraphOptions options;
};

Eigen::Isometry3d ToIsometry(const Eigen::Quaterniond& orientation, const Eigen::Vector3d& position) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = orientation.normalized().toRotationMatrix();
  pose.translation() = position;
  return pose;
}

// Wrong loops for the robustness measurement, seeded: query uniform over the second half of the
// frames, match uniform over the earlier frames at least min_distance_m away in the truth (a
// wrong place), and the pose a false match of one street for another would report: nearly the
// same heading (yaw within +-5 degrees) and the old camera straight ahead (t ~ (+-0.2, 0, -1)).
std::vector<LoopRelativePose> MakeFalseLoops(const std::vector<Eigen::Isometry3d>& truth, int count, std::uint64_t seed,
                                             double min_distance_m) {
  internal::Random rng(seed);
  std::vector<LoopRelativePose> loops;
  const std::size_t n = truth.size();
  for (int made = 0; made < count; ++made) {
    bool found = false;
    for (int attempt = 0; attempt < 10000 && !found; ++attempt) {
      const std::size_t q = n / 2 + rng.Below(n - n / 2);
      if (q == 0) continue;
      const std::size_t m = rng.Below(q);
      if ((truth[q].translation() - truth[m].translation()).norm() < min_distance_m) continue;
      LoopRelativePose loop;
      loop.query = static_cast<int>(q);
      loop.match = static_cast<int>(m);
      loop.has_pose = true;
      const double yaw = (rng.Uniform() * 10.0 - 5.0) * M_PI / 180.0;
      loop.rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
      loop.translation = Eigen::Vector3d(rng.Uniform() * 0.4 - 0.2, 0.0, -1.0).normalized();
      loops.push_back(loop);
      found = true;
    }
    if (!found) {
      throw InvalidArgumentError("--inject-false-loops: found no frame pair " + internal::FormatNumber(min_distance_m) +
                                 " m apart to join (the path is too small)");
    }
  }
  return loops;
}

std::string RpeJson(const RelativeTrajectoryError& rpe) {
  std::ostringstream s;
  s << "{\"delta_m\": " << JsonNumber(rpe.delta_m, 3) << ", \"pairs\": " << rpe.num_pairs
    << ", \"translation_rmse_m\": " << JsonNumber(rpe.translation_rmse_m) << ", \"translation_percent\": "
    << JsonNumber(rpe.translation_percent) << ", \"rotation_rmse_deg\": " << JsonNumber(rpe.rotation_rmse_deg)
    << ", \"rotation_deg_per_m\": " << JsonNumber(rpe.rotation_deg_per_m, 8) << "}";
  return s.str();
}

int RunPosegraph(PosegraphArgs args) {
  args.options.loop_loss = ParsePoseGraphLoss(args.loss);
  args.options.Check();
  if (args.inject_false_loops < 0) throw InvalidArgumentError("--inject-false-loops must be >= 0");
  RelativePoseErrorOptions rpe_options;
  rpe_options.delta_m = args.rpe_delta_m;
  rpe_options.Check();
  RunConfig config = LoadRunConfig(args.common.config, CommonOverrides(args.common));
  // The graph needs odometry: the configured file, else the simulation (odometry.* keys; seed
  // odometry.seed). The default detector mode never reads it, so the loops are run's loops.
  if (config.dataset.odometry_file.empty()) config.dataset.simulate_odometry = true;
  PrepareOutputFolder(args.out);

  const Dataset dataset = Dataset::Open(config.dataset);
  for (const std::string& w : dataset.warnings()) std::cerr << "warning: " << w << "\n";
  if (dataset.size() < 2) throw IoError(config.dataset.root + ": posegraph needs at least 2 frames");
  std::vector<Eigen::Isometry3d> truth, odometry;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const Frame& f = dataset.frame(i);
    if (!f.has_position || !f.has_orientation) {
      throw FormatError(config.dataset.root + ": frame " + std::to_string(f.index) +
                        " has no true pose (position and orientation); posegraph measures against them (KITTI poses, TUM)");
    }
    if (!f.has_odometry) throw FormatError(config.dataset.root + ": frame " + std::to_string(f.index) + " has no odometry");
    truth.push_back(ToIsometry(f.orientation, f.position));
    odometry.push_back(ToIsometry(f.odometry_orientation, f.odometry_position));
  }
  std::cerr << "dataset: " << dataset.size() << " frames from " << config.dataset.root << "\n";

  const std::vector<DetectionResult> results = DetectSequence(config, dataset, args.cache, args.out);
  const RunOutputs outputs = WriteRunOutputs(args.out, config, dataset, results);
  std::string gt_source;
  const std::optional<GroundTruth> gt = BuildGroundTruth(config, dataset, &gt_source);

  std::vector<LoopRelativePose> loops = LoopPoses(results);
  const std::size_t detected = loops.size();
  const std::vector<LoopRelativePose> injected =
      MakeFalseLoops(truth, args.inject_false_loops, args.false_loop_seed, args.false_loop_min_distance_m);
  loops.insert(loops.end(), injected.begin(), injected.end());

  const PoseGraphResult graph = OptimizePoseGraph(odometry, loops, args.options);
  const AbsoluteTrajectoryError ate_before = ComputeAbsoluteTrajectoryError(truth, odometry, TrajectoryAlignment::kSE3);
  const AbsoluteTrajectoryError ate_after = ComputeAbsoluteTrajectoryError(truth, graph.poses, TrajectoryAlignment::kSE3);
  const AbsoluteTrajectoryError sim3_before = ComputeAbsoluteTrajectoryError(truth, odometry, TrajectoryAlignment::kSim3);
  const AbsoluteTrajectoryError sim3_after = ComputeAbsoluteTrajectoryError(truth, graph.poses, TrajectoryAlignment::kSim3);
  const RelativeTrajectoryError rpe_before = ComputeRelativeTrajectoryError(truth, odometry, rpe_options);
  const RelativeTrajectoryError rpe_after = ComputeRelativeTrajectoryError(truth, graph.poses, rpe_options);

  // Which flagged loops were wrong: injected, or a detected FP of the ground truth.
  int outliers_true = 0, outliers_false = 0, outliers_injected = 0, injected_flagged = 0, false_detected = 0;
  for (std::size_t l = 0; l < loops.size(); ++l) {
    const bool is_injected = l >= detected;
    const bool is_false = is_injected || (gt && gt->IsEligible(loops[l].query, loops[l].match) && !gt->IsTrueLoop(loops[l].query, loops[l].match));
    if (!is_injected && is_false && graph.loops[l].used) ++false_detected;
    if (!graph.loops[l].outlier) continue;
    if (is_injected) ++outliers_injected, ++injected_flagged;
    if (is_false) ++outliers_false;
    else ++outliers_true;
  }

  const OdometrySimulationOptions& sim = config.dataset.odometry_simulation;
  std::ostringstream json;
  json << "{\n  \"frames\": " << dataset.size() << ",\n  \"odometry\": ";
  if (!config.dataset.odometry_file.empty()) {
    json << "{\"source\": \"file\", \"file\": " << JsonQuote(config.dataset.odometry_file) << "}";
  } else {
    const OdometryBiases biases = DrawOdometryBiases(sim);
    json << "{\"source\": \"simulated\", \"model\": \"odometry_simulation.h\", \"seed\": " << sim.seed
         << ", \"scale_error\": " << JsonNumber(sim.scale_error) << ", \"heading_drift_deg_per_m\": "
         << JsonNumber(sim.heading_drift_deg_per_m) << ", \"heading_noise_deg_per_sqrt_m\": "
         << JsonNumber(sim.heading_noise_deg_per_sqrt_m) << ", \"translation_noise_m_per_sqrt_m\": "
         << JsonNumber(sim.translation_noise_m_per_sqrt_m) << ", \"drawn_scale_factor\": " << JsonNumber(biases.scale_factor, 8)
         << ", \"drawn_heading_bias_deg_per_m\": " << JsonNumber(biases.heading_bias_deg_per_m, 8) << "}";
  }
  json << ",\n  \"alignment\": \"se3\",\n  \"ate_rmse_before_m\": " << JsonNumber(ate_before.rmse_m)
       << ",\n  \"ate_rmse_after_m\": " << JsonNumber(ate_after.rmse_m)
       << ",\n  \"ate_max_before_m\": " << JsonNumber(ate_before.max_m) << ",\n  \"ate_max_after_m\": " << JsonNumber(ate_after.max_m)
       << ",\n  \"ate_sim3_rmse_before_m\": " << JsonNumber(sim3_before.rmse_m)
       << ",\n  \"ate_sim3_rmse_after_m\": " << JsonNumber(sim3_after.rmse_m)
       << ",\n  \"rpe_before\": " << RpeJson(rpe_before) << ",\n  \"rpe_after\": " << RpeJson(rpe_after)
       << ",\n  \"loops_detected\": " << detected << ",\n  \"loops_injected\": " << injected.size()
       << ",\n  \"false_loop_seed\": " << args.false_loop_seed
       << ",\n  \"loops_without_pose\": " << graph.loops_without_pose << ",\n  \"loops_used\": " << graph.loops_used
       << ",\n  \"loops_metric\": " << graph.loops_metric
       << ",\n  \"loops_rejected\": " << graph.loops_outliers
       << ",\n  \"loops_rejected_true\": " << outliers_true << ",\n  \"loops_rejected_false\": " << outliers_false
       << ",\n  \"injected_rejected\": " << injected_flagged << ",\n  \"detected_false_used\": " << false_detected
       << ",\n  \"ground_truth\": " << JsonQuote(gt ? gt_source : "none")
       << ",\n  \"optimiser\": {\"solves\": " << graph.solves << ", \"iterations\": " << graph.iterations
       << ", \"initial_cost\": " << JsonNumber(graph.initial_cost) << ", \"final_cost\": " << JsonNumber(graph.final_cost)
       << ", \"reoptimised\": " << (graph.reoptimised ? "true" : "false") << ", \"converged\": " << (graph.converged ? "true" : "false") << ", \"message\": " << JsonQuote(graph.solver_message)
       << ",\n    \"poses\": \"se3\", \"loop_residual\": \"rotation + translation direction (scale-free); metric loops: rotation + "
          "translation (m)\", \"use_metric_loops\": " << (args.options.use_metric_loops ? "true" : "false")
       << ", \"loop_metric_rotation_sigma_deg\": " << JsonNumber(args.options.loop_metric_rotation_sigma_deg)
       << ", \"loop_metric_translation_sigma_m\": " << JsonNumber(args.options.loop_metric_translation_sigma_m) << ", \"loss\": "
       << JsonQuote(PoseGraphLossName(args.options.loop_loss)) << ", \"loop_loss_scale\": " << JsonNumber(args.options.loop_loss_scale)
       << ", \"loop_rotation_sigma_deg\": " << JsonNumber(args.options.loop_rotation_sigma_deg)
       << ", \"loop_direction_sigma_deg\": " << JsonNumber(args.options.loop_direction_sigma_deg)
       << ", \"loop_direction_full_weight_m\": " << JsonNumber(args.options.loop_direction_full_weight_m)
       << ", \"odometry_translation_sigma_m_per_sqrt_m\": " << JsonNumber(args.options.odometry_translation_sigma_m_per_sqrt_m)
       << ", \"odometry_rotation_sigma_deg_per_sqrt_m\": " << JsonNumber(args.options.odometry_rotation_sigma_deg_per_sqrt_m)
       << ", \"outlier_sigmas\": " << JsonNumber(args.options.outlier_sigmas)
       << ", \"reoptimise_without_outliers\": " << (args.options.reoptimise_without_outliers ? "true" : "false") << "},\n"
       << "  \"loops\": [";
  for (std::size_t l = 0; l < loops.size(); ++l) {
    const PoseGraphLoopOutcome& o = graph.loops[l];
    json << (l ? ",\n    " : "\n    ") << "{\"query\": " << dataset.frame(static_cast<std::size_t>(o.query)).index
         << ", \"match\": " << dataset.frame(static_cast<std::size_t>(o.match)).index << ", \"injected\": "
         << (l >= detected ? "true" : "false") << ", \"used\": " << (o.used ? "true" : "false")
         << ", \"rejected\": " << (o.outlier ? "true" : "false") << ", \"residual_sigmas\": " << JsonNumber(o.residual_sigmas_after, 3)
         << ", \"rotation_error_before_deg\": " << JsonNumber(o.rotation_error_before_deg, 3)
         << ", \"rotation_error_after_deg\": " << JsonNumber(o.rotation_error_after_deg, 3)
         << ", \"direction_error_before_deg\": " << JsonNumber(o.direction_error_before_deg, 3)
         << ", \"direction_error_after_deg\": " << JsonNumber(o.direction_error_after_deg, 3) << ", \"metric\": "
         << (o.metric ? "true" : "false") << ", \"translation_error_before_m\": " << JsonNumber(o.translation_error_before_m, 3)
         << ", \"translation_error_after_m\": " << JsonNumber(o.translation_error_after_m, 3) << "}";
  }
  json << (loops.empty() ? "]\n}\n" : "\n  ]\n}\n");
  internal::WriteFileAtomically(args.out + "/posegraph.json", json.str());

  std::vector<PlotPath> paths(3);
  paths[0] = {"truth", {}, {150, 150, 150}, 4};
  paths[1] = {"odometry", {}, {0, 140, 255}, 2};
  paths[2] = {"pose graph", {}, {200, 90, 30}, 2};
  for (std::size_t k = 0; k < truth.size(); ++k) {
    paths[0].positions.push_back(truth[k].translation());
    // The estimates SE(3)-aligned onto the truth, as the ATE compares them.
    paths[1].positions.push_back(ate_before.transform.rotation * odometry[k].translation() + ate_before.transform.translation);
    paths[2].positions.push_back(ate_after.transform.rotation * graph.poses[k].translation() + ate_after.transform.translation);
  }
  std::vector<PlotLink> links;
  for (std::size_t l = 0; l < loops.size(); ++l) {
    if (!graph.loops[l].outlier) continue;  // the rejected loops, in red, between their true places
    links.push_back({truth[static_cast<std::size_t>(loops[l].query)].translation(),
                     truth[static_cast<std::size_t>(loops[l].match)].translation(), {40, 40, 220}});
  }
  const std::vector<std::string> notes = {
      "ATE (SE3) before " + JsonNumber(ate_before.rmse_m, 2) + " m",
      "ATE (SE3) after " + JsonNumber(ate_after.rmse_m, 2) + " m",
      "loops used " + std::to_string(graph.loops_used),
      "rejected " + std::to_string(graph.loops_outliers) + " (red)",
      "injected " + std::to_string(injected.size())};
  WriteTopViewPlot(args.out + "/posegraph.png", "pose graph: " + config.dataset.root, paths, links, notes);

  std::cout << "loops: " << detected << " detected (" << graph.loops_without_pose << " without pose), " << injected.size()
            << " injected; " << graph.loops_used << " in the graph (" << graph.loops_metric << " metric), " << graph.loops_outliers << " rejected ("
            << outliers_false << " of them wrong";
  if (!injected.empty()) std::cout << ", " << injected_flagged << " of " << injected.size() << " injected";
  std::cout << ")\n";
  if (outputs.metrics) std::cout << "detector: TP " << outputs.metrics->tp << ", FP " << outputs.metrics->fp << "\n";
  std::cout << "ATE (SE(3) aligned, RMSE): odometry " << JsonNumber(ate_before.rmse_m, 3) << " m -> pose graph "
            << JsonNumber(ate_after.rmse_m, 3) << " m (Sim(3): " << JsonNumber(sim3_before.rmse_m, 3) << " -> "
            << JsonNumber(sim3_after.rmse_m, 3) << " m)\n";
  std::cout << "RPE over " << JsonNumber(rpe_options.delta_m, 0) << " m: translation " << JsonNumber(rpe_before.translation_percent, 3)
            << " % -> " << JsonNumber(rpe_after.translation_percent, 3) << " %, rotation "
            << JsonNumber(rpe_before.rotation_deg_per_m, 5) << " -> " << JsonNumber(rpe_after.rotation_deg_per_m, 5) << " deg/m\n";
  std::cout << "optimiser: " << graph.solves << " solves, " << graph.iterations << " iterations, cost "
            << JsonNumber(graph.initial_cost, 1) << " -> " << JsonNumber(graph.final_cost, 1) << "\n";
  std::cout << "wrote " << args.out << "/posegraph.json, " << args.out << "/posegraph.png\n";
  return kExitOk;
}

}  // namespace

void AddPosegraphCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<PosegraphArgs>();
  CLI::App* cmd = app.add_subcommand(
      "posegraph", "Detect loops as run does, close them in a pose graph over drifting odometry, measure ATE / RPE");
  CommonRunOptionsHelp help;
  help.config = "YAML configuration (see config/); odometry: dataset.odometry_file, else simulated (odometry.* keys)";
  help.set = "Overrides any key: --set odometry.seed=3 (repeatable)";
  AddCommonRunOptions(*cmd, &args->common, help);
  cmd->add_option("--out", args->out, "Output folder")->required();
  cmd->add_option("--cache", args->cache, "Cache folder for features and in-sequence vocabularies (as run)");
  cmd->add_option("--inject-false-loops", args->inject_false_loops,
                  "Add N wrong loops (seeded) to measure the robustness")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--false-loop-seed", args->false_loop_seed, "Seed of the injected loops")->capture_default_str();
  cmd->add_option("--false-loop-min-distance-m", args->false_loop_min_distance_m,
                  "An injected loop joins frames at least this far apart (truth), m")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--rpe-delta-m", args->rpe_delta_m, "RPE pair distance along the path, m")->capture_default_str();
  cmd->add_option("--loss", args->loss, "Robust loss of the loop terms: cauchy, huber or none")->capture_default_str();
  cmd->add_option("--loop-rotation-sigma-deg", args->options.loop_rotation_sigma_deg, "Loop rotation sigma, deg")->capture_default_str();
  cmd->add_option("--loop-direction-sigma-deg", args->options.loop_direction_sigma_deg,
                  "Loop translation-direction sigma, deg")->capture_default_str();
  cmd->add_option("--metric-loops", args->options.use_metric_loops,
                  "Loops with a metric pose (detector.mode localise with odometry) enter with it: true / false")
      ->capture_default_str();
  cmd->add_option("--loop-metric-translation-sigma-m", args->options.loop_metric_translation_sigma_m,
                  "Metric loop translation sigma, m")->capture_default_str();
  cmd->add_option("--outlier-sigmas", args->options.outlier_sigmas,
                  "A loop whose residual exceeds this many sigmas after the solve is rejected")->capture_default_str();
  cmd->callback([action, args] { *action = [args] { return RunPosegraph(*args); }; });
}

}  // namespace loopdetect::cli
