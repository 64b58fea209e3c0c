// Accuracy of an estimated trajectory against the truth, as evo (Grupp 2017) and the TUM RGB-D
// benchmark (Sturm et al. 2012) compute it.
//
// ATE (absolute trajectory error): the estimate's camera centres are aligned to the true ones by
// the least-squares similarity of Umeyama (1991) (rotation R, translation t, and with kSim3 a
// scale s; Horn's closed form for the rotation), then ATE = sqrt(mean_k |p_k - (s R q_k + t)|^2)
// over the poses (p true, q estimated). kSE3 (evo's default, `evo_ape --align`) is right for a
// metric trajectory (stereo, VIO, a metric odometry such as odometry_simulation.h's): a
// scale error stays in the ATE. kSim3 (`--align --correct_scale`) for a monocular trajectory
// of unknown scale.
//
// RPE (relative pose error) over a fixed distance travelled, as evo's `--delta D --delta_unit m`
// and the KITTI benchmark count it: for every start pose i (every `step`-th), j is the first pose
// whose true path distance from i is at least delta_m (no pair when the path ends before);
// E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) with P true and Q estimated camera-to-world poses; the
// translation error is |translation of E| (metres, in camera i's frame) and the rotation error the
// angle of E. Needs no alignment (it is relative).
#pragma once

#include <vector>

#include <Eigen/Geometry>

namespace loopdetect {

enum class TrajectoryAlignment {
  kNone,  // compare the positions as given
  kSE3,   // rotation + translation (metric trajectories)
  kSim3,  // rotation + translation + scale (monocular)
};

// The similarity that maps estimated positions onto true ones: p ~ scale * rotation * q + translation.
struct TrajectoryAlignmentTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;  // 1 unless kSim3
};

// Least-squares alignment (Umeyama 1991) of `estimate` onto `truth` (same length, >= 1 point;
// rotation and scale need >= 3 non-collinear points to be unique, fewer give the identity's
// nearest solution). InvalidArgumentError for different lengths, none, or a non-finite point.
TrajectoryAlignmentTransform AlignTrajectory(const std::vector<Eigen::Vector3d>& truth,
                                             const std::vector<Eigen::Vector3d>& estimate, TrajectoryAlignment alignment);

struct AbsoluteTrajectoryError {
  int num_poses = 0;
  TrajectoryAlignment alignment = TrajectoryAlignment::kSE3;
  TrajectoryAlignmentTransform transform;  // applied to the estimate
  double rmse_m = 0.0;                     // the ATE
  double mean_m = 0.0;
  double median_m = 0.0;                   // the mean of the middle two for an even count
  double max_m = 0.0;
};

// Positions of camera-to-world poses (the camera centres). As AlignTrajectory.
AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(const std::vector<Eigen::Isometry3d>& truth,
                                                       const std::vector<Eigen::Isometry3d>& estimate,
                                                       TrajectoryAlignment alignment = TrajectoryAlignment::kSE3);

struct RelativePoseErrorOptions {
  double delta_m = 100.0;  // path distance between the two poses of a pair, metres (> 0)
  int step = 1;            // every step-th pose starts a pair (>= 1)
  void Check() const;      // InvalidArgumentError listing every bad field
};

struct RelativeTrajectoryError {
  double delta_m = 0.0;
  int num_pairs = 0;                  // 0: the true path is shorter than delta_m (the rest is NaN)
  double translation_rmse_m = 0.0;    // sqrt(mean |t(E)|^2), metres per delta_m travelled
  double translation_mean_m = 0.0;
  // mean over the pairs of |t(E)| / (true path length of the pair), in %: the KITTI number
  double translation_percent = 0.0;
  double rotation_rmse_deg = 0.0;     // sqrt(mean angle(E)^2), degrees
  double rotation_mean_deg = 0.0;
  double rotation_deg_per_m = 0.0;    // mean over the pairs of angle(E) / path length
};

// InvalidArgumentError for lists of different lengths, empty lists, non-finite poses or bad
// options.
RelativeTrajectoryError ComputeRelativeTrajectoryError(const std::vector<Eigen::Isometry3d>& truth,
                                                       const std::vector<Eigen::Isometry3d>& estimate,
                                                       const RelativePoseErrorOptions& options = {});

const char* TrajectoryAlignmentName(TrajectoryAlignment alignment);  // "none", "se3", "sim3"

}  // namespace loopdetect
