// Pose-graph example: a car drives a 100 m x 60 m block twice with drifting odometry; every
// 10th frame of the second lap "detects" a loop to the first lap (with the relative pose a
// verified loop carries: rotation and unit translation, no scale), and the pose graph removes
// the drift. Prints the ATE before and after.
#include <cstdio>
#include <vector>

#include <Eigen/Geometry>

#include "loopdetect/odometry_simulation.h"
#include "loopdetect/pose_graph.h"
#include "loopdetect/trajectory_error.h"

namespace {

// Camera-to-world poses, KITTI convention (y down, z forward), 1 m apart, turning right at the
// corners of the block (yaw about +y).
std::vector<Eigen::Isometry3d> DriveBlock(int laps) {
  std::vector<Eigen::Isometry3d> poses;
  const int sides[4] = {100, 60, 100, 60};
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int lap = 0; lap < laps; ++lap) {
    for (int side : sides) {
      for (int m = 0; m < side; ++m) {
        poses.push_back(pose);
        pose.translate(Eigen::Vector3d(0, 0, 1));  // one metre forward
      }
      pose.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()));
    }
  }
  return poses;
}

}  // namespace

int main() {
  const std::vector<Eigen::Isometry3d> truth = DriveBlock(2);
  const int lap = static_cast<int>(truth.size()) / 2;

  // Drifting odometry (1 % model of odometry_simulation.h, with a stronger heading bias).
  loopdetect::OdometrySimulationOptions simulation;
  simulation.seed = 1;
  simulation.heading_drift_deg_per_m = 0.02;
  const std::vector<Eigen::Isometry3d> odometry = loopdetect::SimulateOdometry(truth, simulation);

  // Loops as the detector reports them: X_match = R X_query + s t, |t| = 1.
  std::vector<loopdetect::LoopRelativePose> loops;
  for (int query = lap + 5; query < static_cast<int>(truth.size()); query += 10) {
    const int match = query - lap + 3;  // the old camera 3 m ahead
    const Eigen::Isometry3d relative = truth[match].inverse() * truth[query];  // query -> match camera
    loopdetect::LoopRelativePose loop;
    loop.query = query;
    loop.match = match;
    loop.has_pose = true;
    loop.rotation = relative.linear();
    loop.translation = relative.translation().normalized();
    loops.push_back(loop);
  }

  loopdetect::PoseGraphOptions options;  // defaults: Cauchy loss, outliers flagged and removed
  const loopdetect::PoseGraphResult result = loopdetect::OptimizePoseGraph(odometry, loops, options);

  const double before = loopdetect::ComputeAbsoluteTrajectoryError(truth, odometry).rmse_m;
  const double after = loopdetect::ComputeAbsoluteTrajectoryError(truth, result.poses).rmse_m;
  std::printf("%d poses, %d loops used, %d rejected, %d solves, %d iterations\n", result.num_poses, result.loops_used,
              result.loops_outliers, result.solves, result.iterations);
  std::printf("ATE (SE(3) aligned): odometry %.2f m -> pose graph %.2f m\n", before, after);
  return after < before ? 0 : 1;
}
