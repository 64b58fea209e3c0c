// Drifting odometry made from true poses, for experiments with a detector that uses odometry
// scale; and the drift of an odometry against the truth, measured as the KITTI odometry
// benchmark does.
//
// Noise model (true camera-to-world poses T_k = [R_k | p_k], k = 0..n-1, in frame order):
//  - Gravity: the first camera is taken as level, so the world's down axis is g = R_0 (0, 1, 0)
//    (camera y points down in KITTI's and every optical camera frame; KITTI's world is camera 0,
//    so g = +y there). Visual-inertial odometry sees gravity, so roll and pitch do not drift;
//    heading (yaw about g) is unobservable and does.
//  - Drawn once per run from options.seed (DrawOdometryBiases): a scale factor
//    s = 1 + scale_error * N(0, 1) and a heading bias b = heading_drift_deg_per_m * N(0, 1)
//    (degrees per metre travelled; expected |b| = 0.8 heading_drift_deg_per_m).
//  - Per step k -> k+1, with the true relative motion D_k = T_k^-1 T_{k+1} = [dR | dt] (dt in
//    camera k) and its length l = |dt|:
//      heading increment  dpsi = b l + heading_noise_deg_per_sqrt_m sqrt(l) N(0, 1)   (degrees)
//      translation        dt'  = s dt + translation_noise_m_per_sqrt_m sqrt(l) (N, N, N)(0, 1)
//      rotation           dR'  = Rot(R_k^T g, dpsi) dR   (yaw about gravity seen from camera k)
//    Noise grows with sqrt(distance), so a run at another frame rate or stride drifts alike.
//  - Odometry O_0 = T_0, O_{k+1} = O_k [dR' | dt']. Equivalently O_k's orientation is
//    Rot(g, psi_k) R_k with psi_k the sum of the increments so far, and each step is the true
//    step, scaled by s and turned by psi_k about g: without noise the odometry of a straight level
//    path is a polygon inscribed in an arc of radius 1 / b (b in rad/m); a positive b turns
//    towards the camera's +x (right, clockwise seen from above).
//
// Drift this gives (translation error of the KITTI metric: segments of 100..800 m from every
// 10th frame, error of the segment's end in the segment's first camera frame / its length):
// a scale error alone gives |s - 1| times the segment's end-to-end distance / L (|s - 1| on a
// straight road); a heading bias b alone about b L / 2 (L the segment length, b in rad/m), so
// 0.0025 deg/m gives about 1 % averaged over the eight lengths. The defaults give about 1 %:
// over 50 seeds on each of the KITTI 00-10 ground-truth trajectories, medians of 0.77-1.38 %
// (0.3 % to 2 % between the 10th and 90th percentile of seeds) and 0.0023 deg/m of rotation error,
// near the rotation error the KITTI benchmark lists for odometries of about 1 % (README, "Odometry").
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

namespace loopdetect {

struct OdometrySimulationOptions {
  // Seed of every random draw (biases and per-step noise; the two streams are independent).
  std::uint64_t seed = 0;
  // Standard deviation of the scale factor's deviation from 1 (0.01 = 1 %); drawn once per run.
  double scale_error = 0.01;
  // Standard deviation of the heading bias, degrees of yaw about gravity per metre travelled;
  // drawn once per run.
  double heading_drift_deg_per_m = 0.0035;
  // Heading random walk: standard deviation of the yaw added over one metre, degrees / sqrt(m).
  double heading_noise_deg_per_sqrt_m = 0.001;
  // Translation random walk: standard deviation per axis of the position error added over one
  // metre, metres / sqrt(m).
  double translation_noise_m_per_sqrt_m = 0.002;

  void Check() const;  // InvalidArgumentError listing every bad field
};

// What a run draws once (see the model above).
struct OdometryBiases {
  double scale_factor = 1.0;            // s, multiplies every translation
  double heading_bias_deg_per_m = 0.0;  // b, degrees of yaw per metre travelled
};

// The biases SimulateOdometry(poses, options) uses: a function of options.seed, scale_error and
// heading_drift_deg_per_m only. Checks options.
OdometryBiases DrawOdometryBiases(const OdometrySimulationOptions& options);

// Odometry poses (camera-to-world, one per true pose, the first equal to it) from true
// camera-to-world poses in frame order, with the biases drawn from options.seed. The same poses
// and options give the same bytes. InvalidArgumentError for bad options or a non-finite pose.
std::vector<Eigen::Isometry3d> SimulateOdometry(const std::vector<Eigen::Isometry3d>& true_poses,
                                                const OdometrySimulationOptions& options);

// Same, with the given biases instead of drawn ones (the per-step noise still comes from
// options.seed): for experiments and tests that need a known scale or heading bias.
std::vector<Eigen::Isometry3d> SimulateOdometry(const std::vector<Eigen::Isometry3d>& true_poses,
                                                const OdometrySimulationOptions& options, const OdometryBiases& biases);

// How far an odometry drifts from the truth.
struct OdometryDrift {
  int num_poses = 0;
  double path_length_m = 0.0;             // along the true poses
  double final_position_error_m = 0.0;    // |odometry position - true position| at the last pose
  double final_position_error_percent = 0.0;  // of path_length_m (0 for a path of length 0)
  // KITTI odometry metric (devkit's evaluate_odometry): for every 10th pose as a start and each
  // length L of 100, 200, ..., 800 m, the segment ends at the first pose whose true distance along
  // the path from the start exceeds L; error E = (O_a^-1 O_b)^-1 (T_a^-1 T_b). The means over all
  // segments of |translation of E| / L and of angle(E) / L. NaN when num_segments is 0 (a path
  // shorter than 100 m).
  int num_segments = 0;
  double segment_translation_error_percent = 0.0;
  double segment_rotation_error_deg_per_m = 0.0;
};

// InvalidArgumentError when the two lists differ in length or are empty.
OdometryDrift MeasureOdometryDrift(const std::vector<Eigen::Isometry3d>& true_poses,
                                   const std::vector<Eigen::Isometry3d>& odometry);

}  // namespace loopdetect
