// Ceres refinement of a relative pose on SO(3) x S^2 with a robust Sampson epipolar cost.
#include <cmath>

#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "loopdetect/verification/epipolar.h"

namespace loopdetect::internal {

namespace {

// Sampson distance (pixels) of one correspondence to F = K^-T [t]x R K^-1, evaluated with
// normalised coordinates x = K^-1 (u, v, 1): the numerator x2^T F u1 equals x2n^T E x1n and the
// pixel-space epipolar lines are K^-T (E x1n) and K^-T (E^T x2n), whose first two components are
// those of E x1n (resp. E^T x2n) divided by (fx, fy). E x1n = t x (R x1n) and
// E^T x2n = R^T (x2n x t). Depends on t only up to scale, which the unit-sphere manifold removes.
struct SampsonResidual {
  SampsonResidual(const CameraIntrinsics& K, const Eigen::Vector2d& p1, const Eigen::Vector2d& p2)
      : inv_fx(1.0 / K.fx),
        inv_fy(1.0 / K.fy),
        x1{(p1.x() - K.cx) / K.fx, (p1.y() - K.cy) / K.fy, 1.0},
        x2{(p2.x() - K.cx) / K.fx, (p2.y() - K.cy) / K.fy, 1.0} {}

  template <typename T>
  bool operator()(const T* quaternion, const T* translation, T* residual) const {
    using std::sqrt;
    const T x1t[3] = {T(x1[0]), T(x1[1]), T(x1[2])};
    const T x2t[3] = {T(x2[0]), T(x2[1]), T(x2[2])};
    T r_x1[3];
    ceres::QuaternionRotatePoint(quaternion, x1t, r_x1);  // R x1 (quaternion need not be unit)
    T line2[3];                                            // E x1 = t x (R x1)
    ceres::CrossProduct(translation, r_x1, line2);
    T x2_cross_t[3];
    ceres::CrossProduct(x2t, translation, x2_cross_t);
    const T conjugate[4] = {quaternion[0], -quaternion[1], -quaternion[2], -quaternion[3]};
    T line1[3];  // E^T x2 = R^T (x2 x t)
    ceres::QuaternionRotatePoint(conjugate, x2_cross_t, line1);
    const T e = x2t[0] * line2[0] + x2t[1] * line2[1] + x2t[2] * line2[2];
    const T a = line2[0] * inv_fx, b = line2[1] * inv_fy, c = line1[0] * inv_fx, d = line1[1] * inv_fy;
    // The denominator vanishes only if both epipolar lines degenerate (t = 0, impossible on S^2).
    residual[0] = e / sqrt(a * a + b * b + c * c + d * d + T(1e-300));
    return true;
  }

  double inv_fx, inv_fy;
  double x1[3], x2[3];
};

}  // namespace

PoseRefinementSummary RefinePose(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points1,
                                 const std::vector<Eigen::Vector2d>& points2, const PoseRefinementOptions& options,
                                 RelativePose* pose) {
  PoseRefinementSummary summary;
  const Eigen::Quaterniond q0(pose->rotation);
  double quaternion[4] = {q0.w(), q0.x(), q0.y(), q0.z()};  // Ceres order: w, x, y, z
  double translation[3] = {pose->translation.x(), pose->translation.y(), pose->translation.z()};

  ceres::Problem::Options problem_options;
  // The loss function is shared by all residual blocks; the problem must not delete it per block.
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.loss_scale_px);
  for (std::size_t i = 0; i < points1.size(); ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampsonResidual, 1, 4, 3>(
                                 new SampsonResidual(K, points1[i], points2[i])),
                             &loss, quaternion, translation);
  }
  problem.SetManifold(quaternion, new ceres::QuaternionManifold());
  problem.SetManifold(translation, new ceres::SphereManifold<3>());

  double cost = 0.0;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  summary.initial_cost = cost;
  summary.final_cost = cost;
  if (options.max_iterations <= 0 || points1.empty()) return summary;

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = 1;  // deterministic, and Verify may already run on many threads
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);

  summary.iterations = ceres_summary.num_successful_steps + ceres_summary.num_unsuccessful_steps;
  if (!ceres_summary.IsSolutionUsable()) return summary;  // keep the initial pose
  // Both costs from Problem::Evaluate (Ceres' own summary may sum in another order and differ in
  // the last bits), so that an unchanged pose reports exactly equal costs.
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  summary.final_cost = cost;

  double r[9];
  ceres::QuaternionToRotation(quaternion, r);
  pose->rotation = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
  pose->translation = Eigen::Vector3d(translation[0], translation[1], translation[2]).normalized();
  return summary;
}

}  // namespace loopdetect::internal
