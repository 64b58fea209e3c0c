#include "loopdetect/pose_graph.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "loopdetect/core/names.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
// Below this camera distance (metres) the predicted direction is normalised by sqrt(|d|^2 +
// kTiny^2): keeps the residual differentiable when two centres coincide.
constexpr double kTiny = 1e-6;

// Angle-axis vector of the unit quaternion q (Eigen order x, y, z, w).
template <typename T>
void QuaternionToAngleAxis(const Eigen::Quaternion<T>& q, T* angle_axis) {
  const T wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
  ceres::QuaternionToAngleAxis(wxyz, angle_axis);  // handles w < 0 (angles up to 180 degrees)
}

// Consecutive poses i, j = i + 1 against the odometry's step Z.
struct OdometryCost {
  OdometryCost(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation, double sigma_t, double sigma_r)
      : rotation_inverse(rotation.conjugate()), translation(translation), inv_sigma_t(1.0 / sigma_t), inv_sigma_r(1.0 / sigma_r) {}

  template <typename T>
  bool operator()(const T* qi_ptr, const T* ci_ptr, const T* qj_ptr, const T* cj_ptr, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qi(qi_ptr), qj(qj_ptr);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> ci(ci_ptr), cj(cj_ptr);
    const Eigen::Quaternion<T> error = rotation_inverse.cast<T>() * (qi.conjugate() * qj);
    QuaternionToAngleAxis(error, residual);
    const Eigen::Matrix<T, 3, 1> t = qi.conjugate() * (cj - ci);
    for (int a = 0; a < 3; ++a) {
      residual[a] *= T(inv_sigma_r);
      residual[3 + a] = (t[a] - T(translation[a])) * T(inv_sigma_t);
    }
    return true;
  }

  Eigen::Quaterniond rotation_inverse;
  Eigen::Vector3d translation;
  double inv_sigma_t, inv_sigma_r;
};

// A loop query q -> match m: rotation R (query -> match camera) and unit direction t, or (metric)
// the translation t in metres.
struct LoopCost {
  LoopCost(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& direction, const PoseGraphOptions& options)
      : rotation_inverse(rotation.conjugate()),
        direction(direction),
        inv_sigma_r(1.0 / (options.loop_rotation_sigma_deg * kDegToRad)),
        inv_sigma_d(1.0 / (options.loop_direction_sigma_deg * kDegToRad)),
        d0_sq(options.loop_direction_full_weight_m * options.loop_direction_full_weight_m) {}
  // A metric loop: the translation in metres with its own sigmas.
  static LoopCost Metric(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation_m, const PoseGraphOptions& options) {
    LoopCost cost(rotation, translation_m.normalized(), options);
    cost.metric = true;
    cost.translation = translation_m;
    cost.inv_sigma_r = 1.0 / (options.loop_metric_rotation_sigma_deg * kDegToRad);
    cost.inv_sigma_t = 1.0 / options.loop_metric_translation_sigma_m;
    return cost;
  }

  template <typename T>
  bool operator()(const T* qq_ptr, const T* cq_ptr, const T* qm_ptr, const T* cm_ptr, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qq(qq_ptr), qm(qm_ptr);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> cq(cq_ptr), cm(cm_ptr);
    const Eigen::Quaternion<T> error = rotation_inverse.cast<T>() * (qm.conjugate() * qq);
    QuaternionToAngleAxis(error, residual);
    const Eigen::Matrix<T, 3, 1> d = qm.conjugate() * (cq - cm);
    if (metric) {
      for (int a = 0; a < 3; ++a) {
        residual[a] *= T(inv_sigma_r);
        residual[3 + a] = (d[a] - T(translation[a])) * T(inv_sigma_t);
      }
      return true;
    }
    const T norm_sq = d.squaredNorm() + T(kTiny * kTiny);
    const T norm = sqrt(norm_sq);
    const T weight = norm / sqrt(norm_sq + T(d0_sq));
    for (int a = 0; a < 3; ++a) {
      residual[a] *= T(inv_sigma_r);
      residual[3 + a] = weight * (d[a] / norm - T(direction[a])) * T(inv_sigma_d);
    }
    return true;
  }

  Eigen::Quaterniond rotation_inverse;
  Eigen::Vector3d direction;
  double inv_sigma_r, inv_sigma_d, d0_sq;
  bool metric = false;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // metric: metres
  double inv_sigma_t = 0.0;
};

void CheckPositive(double value, const char* name, const char* unit, std::string* errors) {
  if (!(value > 0.0) || !std::isfinite(value)) *errors += std::string(" ") + name + " must be > 0 " + unit + " (got " + std::to_string(value) + ");";
}

double AngleDeg(const Eigen::Quaterniond& q) { return Eigen::AngleAxisd(q.normalized()).angle() / kDegToRad; }

// The loop's measurement against poses (q = query, m = match): rotation and direction errors,
// degrees, and the normalised residual's norm.
struct LoopErrors {
  double rotation_deg = 0.0;
  double direction_deg = 0.0;
  double translation_m = 0.0;  // metric loops
  double sigmas = 0.0;
};

LoopErrors EvaluateLoop(const LoopCost& cost, const double* qq, const double* cq, const double* qm, const double* cm) {
  double residual[6];
  cost(qq, cq, qm, cm, residual);
  LoopErrors e;
  for (double r : residual) e.sigmas += r * r;
  e.sigmas = std::sqrt(e.sigmas);
  const Eigen::Map<const Eigen::Quaterniond> mq(qq), mm(qm);
  const Eigen::Map<const Eigen::Vector3d> pq(cq), pm(cm);
  e.rotation_deg = AngleDeg(cost.rotation_inverse * (mm.conjugate() * mq));
  const Eigen::Vector3d d = mm.conjugate() * (pq - pm);
  e.direction_deg = d.norm() < kTiny ? 0.0 : std::acos(std::clamp(d.normalized().dot(cost.direction), -1.0, 1.0)) / kDegToRad;
  if (cost.metric) e.translation_m = (d - cost.translation).norm();
  return e;
}

ceres::LossFunction* MakeLoss(PoseGraphLoss loss, double scale) {
  switch (loss) {
    case PoseGraphLoss::kNone: return nullptr;
    case PoseGraphLoss::kHuber: return new ceres::HuberLoss(scale);
    case PoseGraphLoss::kCauchy: return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

// The loss scales of the graduated solves: loop_loss_initial_scale, divided by 4 while above
// loop_loss_scale, then loop_loss_scale; one solve without a robust loss.
std::vector<double> LossSchedule(const PoseGraphOptions& options) {
  if (options.loop_loss == PoseGraphLoss::kNone) return {options.loop_loss_scale};
  std::vector<double> scales;
  for (double s = options.loop_loss_initial_scale; s > options.loop_loss_scale * (1 + 1e-9); s /= 4) scales.push_back(s);
  scales.push_back(options.loop_loss_scale);
  return scales;
}

}  // namespace

PoseGraphLoss ParsePoseGraphLoss(const std::string& name) {
  const std::string n = internal::CanonicalName(name);
  if (n == "none") return PoseGraphLoss::kNone;
  if (n == "huber") return PoseGraphLoss::kHuber;
  if (n == "cauchy") return PoseGraphLoss::kCauchy;
  throw InvalidArgumentError("unknown pose-graph loss '" + name + "' (none, huber, cauchy)");
}

const char* PoseGraphLossName(PoseGraphLoss loss) {
  switch (loss) {
    case PoseGraphLoss::kNone: return "none";
    case PoseGraphLoss::kHuber: return "huber";
    case PoseGraphLoss::kCauchy: return "cauchy";
  }
  return "?";
}

void PoseGraphOptions::Check() const {
  std::string errors;
  CheckPositive(odometry_translation_sigma_m_per_sqrt_m, "odometry_translation_sigma_m_per_sqrt_m", "m/sqrt(m)", &errors);
  CheckPositive(odometry_min_translation_sigma_m, "odometry_min_translation_sigma_m", "m", &errors);
  CheckPositive(odometry_rotation_sigma_deg_per_sqrt_m, "odometry_rotation_sigma_deg_per_sqrt_m", "deg/sqrt(m)", &errors);
  CheckPositive(odometry_min_rotation_sigma_deg, "odometry_min_rotation_sigma_deg", "deg", &errors);
  CheckPositive(loop_rotation_sigma_deg, "loop_rotation_sigma_deg", "deg", &errors);
  CheckPositive(loop_direction_sigma_deg, "loop_direction_sigma_deg", "deg", &errors);
  CheckPositive(loop_direction_full_weight_m, "loop_direction_full_weight_m", "m", &errors);
  CheckPositive(loop_metric_rotation_sigma_deg, "loop_metric_rotation_sigma_deg", "deg", &errors);
  CheckPositive(loop_metric_translation_sigma_m, "loop_metric_translation_sigma_m", "m", &errors);
  CheckPositive(loop_loss_scale, "loop_loss_scale", "sigmas", &errors);
  CheckPositive(loop_loss_initial_scale, "loop_loss_initial_scale", "sigmas", &errors);
  CheckPositive(outlier_sigmas, "outlier_sigmas", "sigmas", &errors);
  if (loop_loss != PoseGraphLoss::kNone && loop_loss != PoseGraphLoss::kHuber && loop_loss != PoseGraphLoss::kCauchy)
    errors += " loop_loss is not a PoseGraphLoss;";
  if (max_iterations < 1) errors += " max_iterations must be >= 1 (got " + std::to_string(max_iterations) + ");";
  if (num_threads < 1) errors += " num_threads must be >= 1 (got " + std::to_string(num_threads) + ");";
  if (!errors.empty()) throw InvalidArgumentError("invalid pose-graph options:" + errors);
}

PoseGraphResult OptimizePoseGraph(const std::vector<Eigen::Isometry3d>& odometry, const std::vector<LoopRelativePose>& loops,
                                  const PoseGraphOptions& options) {
  options.Check();
  const int n = static_cast<int>(odometry.size());
  if (n < 2) throw InvalidArgumentError("OptimizePoseGraph: needs at least 2 poses (got " + std::to_string(n) + ")");
  for (int k = 0; k < n; ++k) {
    if (!odometry[static_cast<std::size_t>(k)].matrix().allFinite())
      throw InvalidArgumentError("OptimizePoseGraph: odometry pose " + std::to_string(k) + " is not finite");
  }
  for (std::size_t l = 0; l < loops.size(); ++l) {
    const LoopRelativePose& loop = loops[l];
    const std::string which = "OptimizePoseGraph: loop " + std::to_string(l) + " (" + std::to_string(loop.query) + " -> " +
                              std::to_string(loop.match) + ")";
    if (loop.query < 0 || loop.query >= n || loop.match < 0 || loop.match >= n)
      throw InvalidArgumentError(which + " names a pose outside 0.." + std::to_string(n - 1));
    if (loop.query == loop.match) throw InvalidArgumentError(which + " joins a pose to itself");
    if (loop.has_pose && (!loop.rotation.allFinite() || !loop.translation.allFinite() || loop.translation.norm() < 1e-12))
      throw InvalidArgumentError(which + ": the rotation or translation is not finite, or the translation is zero");
    if (loop.has_metric_pose && (!loop.metric_rotation.allFinite() || !loop.metric_translation.allFinite()))
      throw InvalidArgumentError(which + ": the metric pose is not finite");
  }

  // Parameters: per pose a quaternion (x, y, z, w) and the camera centre.
  std::vector<Eigen::Quaterniond> rotations(static_cast<std::size_t>(n));
  std::vector<Eigen::Vector3d> centres(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    rotations[static_cast<std::size_t>(k)] = Eigen::Quaterniond(odometry[static_cast<std::size_t>(k)].linear()).normalized();
    centres[static_cast<std::size_t>(k)] = odometry[static_cast<std::size_t>(k)].translation();
  }
  auto q = [&](int k) { return rotations[static_cast<std::size_t>(k)].coeffs().data(); };
  auto c = [&](int k) { return centres[static_cast<std::size_t>(k)].data(); };

  PoseGraphResult result;
  result.num_poses = n;
  result.loops_given = static_cast<int>(loops.size());
  result.loops.resize(loops.size());

  // Declared before the problem, which refers to them (and owns neither).
  ceres::EigenQuaternionManifold quaternion_manifold;
  const std::vector<double> schedule = LossSchedule(options);
  // One loss shared by every loop term; its scale is changed between the graduated solves.
  ceres::LossFunctionWrapper loss(MakeLoss(options.loop_loss, schedule.front()), ceres::TAKE_OWNERSHIP);
  ceres::LossFunction* loop_loss = options.loop_loss == PoseGraphLoss::kNone ? nullptr : &loss;
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);

  for (int k = 0; k + 1 < n; ++k) {
    const Eigen::Isometry3d step = odometry[static_cast<std::size_t>(k)].inverse() * odometry[static_cast<std::size_t>(k + 1)];
    const double length = step.translation().norm();
    const double sigma_t = std::max(options.odometry_min_translation_sigma_m,
                                    options.odometry_translation_sigma_m_per_sqrt_m * std::sqrt(length));
    const double sigma_r = std::max(options.odometry_min_rotation_sigma_deg,
                                    options.odometry_rotation_sigma_deg_per_sqrt_m * std::sqrt(length)) * kDegToRad;
    auto* cost = new ceres::AutoDiffCostFunction<OdometryCost, 6, 4, 3, 4, 3>(
        new OdometryCost(Eigen::Quaterniond(step.linear()).normalized(), step.translation(), sigma_t, sigma_r));
    problem.AddResidualBlock(cost, nullptr, q(k), c(k), q(k + 1), c(k + 1));
    ++result.num_odometry_constraints;
  }
  for (int k = 0; k < n; ++k) problem.SetManifold(q(k), &quaternion_manifold);
  problem.SetParameterBlockConstant(q(0));  // the gauge: the first pose stays where it is
  problem.SetParameterBlockConstant(c(0));

  std::vector<std::unique_ptr<LoopCost>> loop_costs(loops.size());  // for the errors, before and after
  std::vector<ceres::ResidualBlockId> loop_blocks(loops.size(), nullptr);
  for (std::size_t l = 0; l < loops.size(); ++l) {
    const LoopRelativePose& loop = loops[l];
    PoseGraphLoopOutcome& outcome = result.loops[l];
    outcome.query = loop.query;
    outcome.match = loop.match;
    const bool metric = options.use_metric_loops && loop.has_metric_pose;
    if (!loop.has_pose && !metric) {
      ++result.loops_without_pose;
      continue;
    }
    if (metric) {
      loop_costs[l] = std::make_unique<LoopCost>(
          LoopCost::Metric(Eigen::Quaterniond(loop.metric_rotation).normalized(), loop.metric_translation, options));
      ++result.loops_metric;
    } else {
      loop_costs[l] = std::make_unique<LoopCost>(Eigen::Quaterniond(loop.rotation).normalized(), loop.translation.normalized(), options);
    }
    const LoopErrors before = EvaluateLoop(*loop_costs[l], q(loop.query), c(loop.query), q(loop.match), c(loop.match));
    outcome.used = true;
    outcome.metric = metric;
    outcome.rotation_error_before_deg = before.rotation_deg;
    outcome.direction_error_before_deg = before.direction_deg;
    outcome.translation_error_before_m = before.translation_m;
    auto* cost = new ceres::AutoDiffCostFunction<LoopCost, 6, 4, 3, 4, 3>(new LoopCost(*loop_costs[l]));
    loop_blocks[l] = problem.AddResidualBlock(cost, loop_loss, q(loop.query), c(loop.query), q(loop.match), c(loop.match));
    ++result.loops_used;
  }
  if (result.loops_used == 0) {  // the odometry is all there is: nothing to correct
    result.poses = odometry;
    result.converged = true;
    result.solver_message = "no loop with a pose: the odometry is returned unchanged";
    return result;
  }

  ceres::Solver::Options solver_options;
  // Sparse Cholesky suits a chain with a few long edges; Eigen's is always compiled into Ceres.
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  result.converged = true;
  auto solve = [&] {
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (result.solves == 0) result.initial_cost = summary.initial_cost;
    ++result.solves;
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;  // iteration 0 is the start
    result.final_cost = summary.final_cost;
    result.converged = result.converged && summary.termination_type == ceres::CONVERGENCE;
    result.solver_message = summary.message;
  };
  for (std::size_t stage = 0; stage < schedule.size(); ++stage) {
    if (stage > 0) loss.Reset(MakeLoss(options.loop_loss, schedule[stage]), ceres::TAKE_OWNERSHIP);
    solve();
  }

  for (std::size_t l = 0; l < loops.size(); ++l) {
    if (!loop_costs[l]) continue;
    const LoopRelativePose& loop = loops[l];
    const LoopErrors after = EvaluateLoop(*loop_costs[l], q(loop.query), c(loop.query), q(loop.match), c(loop.match));
    PoseGraphLoopOutcome& outcome = result.loops[l];
    outcome.residual_sigmas_after = after.sigmas;
    outcome.outlier = after.sigmas > options.outlier_sigmas;
    if (outcome.outlier) ++result.loops_outliers;
  }
  if (options.reoptimise_without_outliers && result.loops_outliers > 0 && result.loops_outliers < result.loops_used) {
    for (std::size_t l = 0; l < loops.size(); ++l)
      if (result.loops[l].outlier) problem.RemoveResidualBlock(loop_blocks[l]);
    solve();
    result.reoptimised = true;
  }
  for (std::size_t l = 0; l < loops.size(); ++l) {
    if (!loop_costs[l]) continue;
    const LoopRelativePose& loop = loops[l];
    const LoopErrors after = EvaluateLoop(*loop_costs[l], q(loop.query), c(loop.query), q(loop.match), c(loop.match));
    result.loops[l].rotation_error_after_deg = after.rotation_deg;
    result.loops[l].direction_error_after_deg = after.direction_deg;
    result.loops[l].translation_error_after_m = after.translation_m;
  }

  result.poses.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = rotations[static_cast<std::size_t>(k)].normalized().toRotationMatrix();
    pose.translation() = centres[static_cast<std::size_t>(k)];
    result.poses[static_cast<std::size_t>(k)] = pose;
  }
  return result;
}

}  // namespace loopdetect
