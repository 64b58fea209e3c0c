// Pose-graph optimisation (Ceres) of camera poses from drifting odometry and the detector's loops:
// what a SLAM back end does with a verified loop.
//
// Poses: full SE(3), camera-to-world (rotation as a unit quaternion on Ceres' manifold, camera
// centre in metres), one per frame. No planar assumption, although the renders are of a car on a
// road: the odometry of odometry_simulation.h keeps roll and pitch (an inertial sensor sees
// gravity), and a 6-DoF graph needs nothing from the caller that a 4-DoF one would (the gravity
// axis). The first pose is held fixed (the gauge).
//
// Constraints:
//  - Odometry: consecutive poses k, k+1 with the measured relative pose Z = O_k^-1 O_{k+1}. The
//    residual is (angle-axis of Z_R^T R_k^T R_{k+1}) / sigma_r and (R_k^T (c_{k+1} - c_k) - Z_t)
//    / sigma_t, sigmas growing with sqrt(step length) as the odometry's random walk does.
//  - Loop (LoopRelativePose: X_match = R X_query + s t, |t| = 1, monocular: the scale s is
//    unknown). Scale-free: rotation (angle-axis of R^T R_m^T R_q) / loop_rotation_sigma_deg and the
//    direction u - t with u = d / |d|, d = R_m^T (c_q - c_m) the predicted direction to the
//    query's centre in the match camera; |u - t| = 2 sin(angle / 2) grows with the angle up to
//    180 degrees (a cross product would fall back to 0 at 180). The direction term is weighted by
//    |d| / sqrt(|d|^2 + d0^2) (d0 = loop_direction_full_weight_m): between nearly coincident
//    camera centres the direction is barely determined by the images (README, pose errors) and
//    would otherwise pull hardest exactly where it knows least. The distance along t is left to
//    the odometry: nothing in a monocular loop measures it, and taking it from the drifting
//    odometry would feed the drift back in.
//  - A loop with a metric pose (use_metric_loops): the same rotation term, and the translation
//    (R_m^T (c_q - c_m) - t_metric) / loop_metric_translation_sigma_m: the detector took its
//    scale from the old frames' odometry, locally metric, so it does not feed the drift back.
//  - The loop terms go through a robust loss (Cauchy by default) on the residual in sigmas, so
//    that one wrong loop cannot wreck the map. Graduated (the simplest form of graduated
//    non-convexity, Yang et al. 2020): at the odometry a drift of many sigmas makes every true
//    loop look like an outlier to a tight loss (on the demo the heading has drifted 11 degrees
//    when the loop closes: 11 sigmas), so the first solve uses a wide loss
//    (loop_loss_initial_scale sigmas, nearly least squares), each next one a scale 4 times
//    smaller, down to loop_loss_scale. After the last, a loop whose residual exceeds
//    outlier_sigmas is flagged an outlier, and (reoptimise_without_outliers) the graph is solved
//    once more without the flagged loops.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "loopdetect/pose_error.h"

namespace loopdetect {

enum class PoseGraphLoss {
  kNone,    // plain least squares: every loop at full weight
  kHuber,   // linear beyond loop_loss_scale sigmas
  kCauchy,  // logarithmic beyond loop_loss_scale sigmas (a wrong loop's pull fades)
};

// "none", "huber", "cauchy" (case-insensitive); InvalidArgumentError naming the valid ones.
PoseGraphLoss ParsePoseGraphLoss(const std::string& name);
const char* PoseGraphLossName(PoseGraphLoss loss);

struct PoseGraphOptions {
  // Odometry sigmas of one step, growing with sqrt(step length) as a random walk's. Generous
  // against odometry_simulation.h's random walks (0.002 m/sqrt(m), 0.001 deg/sqrt(m)) on purpose:
  // its scale error (1 %) and heading bias (0.0035 deg/m) are systematic, and a bias b over a
  // loop of length L drifts b L, which a random walk of sigma s only reaches at s = b sqrt(L)
  // (0.0035 deg/m over 1 km: 0.11 deg/sqrt(m)). Sigmas that small would make the odometry
  // stiffer than the loops and leave the drift in place.
  // Translation, per axis: metres per sqrt(metre) of the step, at least the minimum.
  double odometry_translation_sigma_m_per_sqrt_m = 0.05;
  double odometry_min_translation_sigma_m = 0.001;  // metres, for steps of (almost) no length
  // Rotation, per axis: degrees per sqrt(metre) of the step, at least the minimum.
  double odometry_rotation_sigma_deg_per_sqrt_m = 0.1;
  double odometry_min_rotation_sigma_deg = 0.002;  // degrees
  // Loop rotation sigma per axis, degrees (the verifier's poses: median error 0.3, p90 1.3 on the
  // demo with DLoopDetector's settings).
  double loop_rotation_sigma_deg = 1.0;
  // Loop translation-direction sigma, degrees (of the angle between predicted and measured
  // direction, at full weight).
  double loop_direction_sigma_deg = 20.0;
  // Camera distance (metres) at which the direction term has weight 1/sqrt(2); > 0.
  double loop_direction_full_weight_m = 1.0;
  // Loops with a metric pose (LoopRelativePose::has_metric_pose: localised with odometry) enter
  // with it instead: its rotation, and its translation in metres in place of the direction (the
  // scale of the old frames' odometry where the loop closes, which the drift since has not
  // touched). Off: every loop is scale-free.
  bool use_metric_loops = true;
  // Their sigmas, per axis: about the p90 of the metric poses' errors on the dev renders (README,
  // "Pose graph").
  double loop_metric_rotation_sigma_deg = 0.5;
  double loop_metric_translation_sigma_m = 0.5;
  PoseGraphLoss loop_loss = PoseGraphLoss::kCauchy;
  // Where the robust loss starts to bend in the last graduated solve, in sigmas of the loop
  // residual (> 0).
  double loop_loss_scale = 1.0;
  // ... and in the first (> 0; no larger than loop_loss_scale: a single solve).
  double loop_loss_initial_scale = 64.0;
  // After the solve a loop is an outlier when its residual, in sigmas (norm of the normalised
  // rotation and direction terms together), exceeds this (> 0).
  double outlier_sigmas = 5.0;
  // Solve again with the outliers removed (their pull, even robustified, bends the map a little);
  // not when every loop is flagged (nothing would be left to correct the drift).
  bool reoptimise_without_outliers = true;
  int max_iterations = 200;   // Ceres iterations per solve (>= 1)
  int num_threads = 1;        // Ceres threads (>= 1)

  void Check() const;  // InvalidArgumentError listing every bad field
};

// One loop after the optimisation.
struct PoseGraphLoopOutcome {
  int query = 0;
  int match = 0;
  bool used = false;     // entered the graph (false: no pose, nor a metric one in use)
  bool outlier = false;  // flagged after the graduated solves by its residual
  bool metric = false;   // entered with its metric pose (use_metric_loops)
  // Errors of the loop's measurement against the poses before (the odometry) and after the
  // optimisation: rotation angle and translation direction angle, degrees.
  double rotation_error_before_deg = 0.0;
  double rotation_error_after_deg = 0.0;
  double direction_error_before_deg = 0.0;
  double direction_error_after_deg = 0.0;
  // Metric loops: |R_m^T (c_q - c_m) - t_metric| before and after, metres (0 for the others).
  double translation_error_before_m = 0.0;
  double translation_error_after_m = 0.0;
  double residual_sigmas_after = 0.0;  // norm of the normalised loop residual after the graduated solves
};

struct PoseGraphResult {
  std::vector<Eigen::Isometry3d> poses;  // optimised camera-to-world poses, in the odometry's frame
  int num_poses = 0;
  int num_odometry_constraints = 0;
  int loops_given = 0;
  int loops_without_pose = 0;  // given but not used: no relative pose (nor a metric one in use)
  int loops_used = 0;          // in the graph of the graduated solves
  int loops_metric = 0;        // of them, with their metric pose
  int loops_outliers = 0;      // flagged (and removed from the second solve when reoptimising)
  std::vector<PoseGraphLoopOutcome> loops;  // one per loop given, in order
  int solves = 0;              // Ceres solves: 0 (no loop with a pose: nothing to optimise), the graduated ones, + 1 when reoptimised
  bool reoptimised = false;    // solved again without the outliers
  int iterations = 0;          // Ceres iterations over every solve
  // Ceres cost (0.5 * sum of robustified squared normalised residuals) of the first solve's graph
  // (its wide loss) at the odometry, and of the last solve's graph at the result.
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool converged = false;      // every solve ended in Ceres' CONVERGENCE
  std::string solver_message;  // Ceres' message of the last solve
};

// Optimises `odometry` (camera-to-world poses in frame order; consecutive poses give the odometry
// constraints) with `loops` (query / match are positions in `odometry`). InvalidArgumentError for
// bad options, fewer than 2 poses, a non-finite pose, a loop naming a pose out of range or itself,
// or a loop with a non-finite or zero pose.
PoseGraphResult OptimizePoseGraph(const std::vector<Eigen::Isometry3d>& odometry, const std::vector<LoopRelativePose>& loops,
                                  const PoseGraphOptions& options = {});

}  // namespace loopdetect
