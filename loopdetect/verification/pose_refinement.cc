// Ceres refinement of a relative pose on SO(3) x S^2 with a robust Sampson epipolar cost.
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "loopdetect/verification/epipolar.h"

namespace loopdetect::internal {

SampsonPoint::SampsonPoint(const CameraIntrinsics& K, const Eigen::Vector2d& p1, const Eigen::Vector2d& p2)
    : inv_fx(1.0 / K.fx), inv_fy(1.0 / K.fy), x1(NormalisedPoint(K, p1)), x2(NormalisedPoint(K, p2)) {}

// Evaluated with normalised coordinates x = K^-1 (u, v, 1): the numerator x2^T F x1 equals
// x2n^T E x1n, and the pixel-space epipolar lines are K^-T (E x1n) and K^-T (E^T x2n), whose
// first two components are those of E x1n (resp. E^T x2n) divided by (fx, fy). With y = R x1 and
// m = x2 x t: e = x2^T [t]x R x1 = m . y, E x1 = l2 = t x y, E^T x2 = l1 = R^T m, and
// r = e / sqrt(a^2 + b^2 + c^2 + d^2) with (a, b) = l2_xy / (fx, fy), (c, d) = l1_xy / (fx, fy).
// r depends on t only up to scale (the unit-sphere manifold removes it) and on R only up to
// scale, so with R = M(q) / |q|^2 (M quadratic in q; like Ceres' QuaternionRotatePoint, any
// non-zero norm) dr/dq_k = <dr/dR, dM/dq_k> / |q|^2: the derivative of 1/|q|^2 multiplies
// <dr/dR, R> = 0.
double SampsonResidual(const SampsonPoint& p, const double* q, const double* t_in, double* dr_dq, double* dr_dt) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double s = w * w + x * x + y * y + z * z;
  Eigen::Matrix3d M;
  M << w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (w * y + x * z),  //
      2.0 * (w * z + x * y), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x),    //
      2.0 * (x * z - w * y), 2.0 * (w * x + y * z), w * w - x * x - y * y + z * z;
  const Eigen::Matrix3d R = M / s;
  const Eigen::Vector3d t(t_in[0], t_in[1], t_in[2]);
  const Eigen::Vector3d ry = R * p.x1;
  const Eigen::Vector3d m = p.x2.cross(t);
  const Eigen::Vector3d line2 = t.cross(ry);
  const Eigen::Vector3d line1 = R.transpose() * m;
  const double e = m.dot(ry);
  const double a = line2.x() * p.inv_fx, b = line2.y() * p.inv_fy, c = line1.x() * p.inv_fx, d = line1.y() * p.inv_fy;
  // The denominator vanishes only if both epipolar lines degenerate (t = 0, impossible on S^2).
  const double u = 1.0 / std::sqrt(a * a + b * b + c * c + d * d + 1e-300);
  const double r = e * u;
  if (dr_dq == nullptr && dr_dt == nullptr) return r;

  // dr = u de - e u^3 (a da + b db + c dc + d dd).
  const double k = e * u * u * u;
  // d(a, b)/dR_ij = ([t]x)_{0|1, i} x1_j / (fx|fy); d(c, d)/dR_ij = m_i delta_{j, 0|1} / (fx|fy).
  const Eigen::Vector3d v(b * p.inv_fy * t.z(), -a * p.inv_fx * t.z(), a * p.inv_fx * t.y() - b * p.inv_fy * t.x());
  const Eigen::Vector3d cd(c * p.inv_fx, d * p.inv_fy, 0.0);
  if (dr_dq != nullptr) {
    const Eigen::Matrix3d G = m * (u * p.x1 - k * cd).transpose() - k * v * p.x1.transpose();  // dr/dR
    Eigen::Matrix3d dM[4];  // dM/dq_k / 2
    dM[0] << w, -z, y, z, w, -x, -y, x, w;
    dM[1] << x, y, z, y, -x, -w, z, w, -x;
    dM[2] << -y, x, w, x, y, z, -w, z, -y;
    dM[3] << -z, -w, x, w, -z, y, x, y, z;
    for (int i = 0; i < 4; ++i) dr_dq[i] = 2.0 * (G.array() * dM[i].array()).sum() / s;
  }
  if (dr_dt != nullptr) {
    // de/dt = y x x2; d l2_0/dt = (0, y_z, -y_y), d l2_1/dt = (-y_z, 0, y_x); d l1_k/dt = R_col_k x x2.
    const Eigen::Vector3d dl2_0(0.0, ry.z(), -ry.y()), dl2_1(-ry.z(), 0.0, ry.x());
    const Eigen::Vector3d g = u * ry.cross(p.x2) -
                              k * (a * p.inv_fx * dl2_0 + b * p.inv_fy * dl2_1 + c * p.inv_fx * R.col(0).cross(p.x2) +
                                   d * p.inv_fy * R.col(1).cross(p.x2));
    dr_dt[0] = g.x();
    dr_dt[1] = g.y();
    dr_dt[2] = g.z();
  }
  return r;
}

namespace {

// One correspondence's Sampson residual with its analytic Jacobian (a third of the cost of
// automatic differentiation with 7-dimensional jets, which dominated the verification time).
class SampsonCost final : public ceres::SizedCostFunction<1, 4, 3> {
 public:
  explicit SampsonCost(const SampsonPoint& point) : point_(point) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = SampsonResidual(point_, parameters[0], parameters[1], jacobians ? jacobians[0] : nullptr,
                                   jacobians ? jacobians[1] : nullptr);
    return std::isfinite(residuals[0]);
  }

 private:
  const SampsonPoint point_;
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
    problem.AddResidualBlock(new SampsonCost(SampsonPoint(K, points1[i], points2[i])), &loss, quaternion, translation);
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

bool EstimatePoseCovariance(const CameraIntrinsics& K, const std::vector<Eigen::Vector2d>& points1,
                            const std::vector<Eigen::Vector2d>& points2, double loss_scale_px, const RelativePose& pose,
                            PoseCovariance* out) {
  const std::size_t n = points1.size();
  if (n < 6) return false;
  const Eigen::Quaterniond q0(pose.rotation);
  const double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  const Eigen::Vector3d t = pose.translation.normalized();
  // An orthonormal basis of the plane orthogonal to t.
  const Eigen::Vector3d helper = std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d b1 = t.cross(helper).normalized();
  const Eigen::Vector3d b2 = t.cross(b1);
  // dq / d_theta at 0 for q' = quat(d_theta) * q (left perturbation, half angle).
  Eigen::Matrix<double, 4, 3> dq;
  dq << -q[1], -q[2], -q[3],  //
      q[0], q[3], -q[2],      //
      -q[3], q[0], q[1],      //
      q[2], -q[1], q[0];
  dq *= 0.5;
  Eigen::Matrix<double, 5, 5> information = Eigen::Matrix<double, 5, 5>::Zero();
  double weighted_sq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double dr_dq[4], dr_dt[3];
    const double r = SampsonResidual(SampsonPoint(K, points1[i], points2[i]), q, t.data(), dr_dq, dr_dt);
    if (!std::isfinite(r)) return false;
    const double w = std::abs(r) <= loss_scale_px ? 1.0 : loss_scale_px / std::abs(r);
    Eigen::Matrix<double, 1, 5> j;
    j.head<3>() = Eigen::Map<const Eigen::Matrix<double, 1, 4>>(dr_dq) * dq;
    const Eigen::Map<const Eigen::Matrix<double, 1, 3>> gt(dr_dt);
    j(3) = gt.dot(b1.transpose());
    j(4) = gt.dot(b2.transpose());
    information += w * j.transpose() * j;
    weighted_sq += w * r * r;
  }
  Eigen::LDLT<Eigen::Matrix<double, 5, 5>> ldlt(information);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || ldlt.vectorD().minCoeff() <= 1e-12 * ldlt.vectorD().maxCoeff())
    return false;
  const double variance = weighted_sq / static_cast<double>(n - 5);
  out->sigma_px = std::sqrt(variance);
  out->covariance = variance * ldlt.solve(Eigen::Matrix<double, 5, 5>::Identity());
  out->covariance = 0.5 * (out->covariance + out->covariance.transpose()).eval();
  out->translation_basis.col(0) = b1;
  out->translation_basis.col(1) = b2;
  return true;
}

}  // namespace loopdetect::internal
