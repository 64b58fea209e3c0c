#include "loopdetect/odometry_simulation.h"

#include <cmath>
#include <limits>
#include <string>

#include "loopdetect/core/random.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
// Stream indices under options.seed: the biases do not depend on the number of poses.
constexpr std::uint64_t kBiasStream = 0;
constexpr std::uint64_t kStepStream = 1;

// Standard normal by Box-Muller on the portable generator (std::normal_distribution differs
// between standard libraries).
double Gaussian(internal::Random& rng) {
  const double u1 = 1.0 - rng.Uniform();  // (0, 1]: log stays finite
  const double u2 = rng.Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

bool IsFinite(const Eigen::Isometry3d& pose) { return pose.matrix().allFinite(); }

void CheckNonNegative(double value, const char* name, const char* unit, std::string* errors) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    *errors += std::string(" ") + name + " must be >= 0 " + unit + " (got " + internal::FormatNumber(value) + ");";
  }
}

}  // namespace

void OdometrySimulationOptions::Check() const {
  std::string errors;
  CheckNonNegative(scale_error, "scale_error", "(a fraction)", &errors);
  if (scale_error >= 0.2) errors += " scale_error must be < 0.2 (a scale factor near 0 or below is no odometry);";
  CheckNonNegative(heading_drift_deg_per_m, "heading_drift_deg_per_m", "deg/m", &errors);
  CheckNonNegative(heading_noise_deg_per_sqrt_m, "heading_noise_deg_per_sqrt_m", "deg/sqrt(m)", &errors);
  CheckNonNegative(translation_noise_m_per_sqrt_m, "translation_noise_m_per_sqrt_m", "m/sqrt(m)", &errors);
  if (!errors.empty()) throw InvalidArgumentError("invalid odometry simulation options:" + errors);
}

OdometryBiases DrawOdometryBiases(const OdometrySimulationOptions& options) {
  options.Check();
  internal::Random rng(internal::DeriveSeed(options.seed, kBiasStream));
  OdometryBiases biases;
  biases.scale_factor = 1.0 + options.scale_error * Gaussian(rng);
  biases.heading_bias_deg_per_m = options.heading_drift_deg_per_m * Gaussian(rng);
  return biases;
}

std::vector<Eigen::Isometry3d> SimulateOdometry(const std::vector<Eigen::Isometry3d>& true_poses,
                                                const OdometrySimulationOptions& options) {
  return SimulateOdometry(true_poses, options, DrawOdometryBiases(options));
}

std::vector<Eigen::Isometry3d> SimulateOdometry(const std::vector<Eigen::Isometry3d>& true_poses,
                                                const OdometrySimulationOptions& options, const OdometryBiases& biases) {
  options.Check();
  if (!std::isfinite(biases.scale_factor) || !std::isfinite(biases.heading_bias_deg_per_m)) {
    throw InvalidArgumentError("odometry biases must be finite (scale factor " + internal::FormatNumber(biases.scale_factor) +
                               ", heading bias " + internal::FormatNumber(biases.heading_bias_deg_per_m) + " deg/m)");
  }
  for (std::size_t k = 0; k < true_poses.size(); ++k) {
    if (!IsFinite(true_poses[k])) {
      throw InvalidArgumentError("true pose " + std::to_string(k) + " has a non-finite entry; cannot simulate odometry");
    }
  }
  std::vector<Eigen::Isometry3d> odometry;
  if (true_poses.empty()) return odometry;
  odometry.reserve(true_poses.size());
  odometry.push_back(true_poses.front());
  const Eigen::Vector3d down_world = true_poses.front().linear() * Eigen::Vector3d::UnitY();
  internal::Random rng(internal::DeriveSeed(options.seed, kStepStream));
  for (std::size_t k = 0; k + 1 < true_poses.size(); ++k) {
    const Eigen::Isometry3d step = true_poses[k].inverse() * true_poses[k + 1];
    const double length = step.translation().norm();
    const double sqrt_length = std::sqrt(length);
    // The draws are made at every step, also one of length 0, so that a run's noise at step k
    // does not depend on earlier steps' lengths.
    const double heading_noise = Gaussian(rng);
    const Eigen::Vector3d translation_noise(Gaussian(rng), Gaussian(rng), Gaussian(rng));
    const double dpsi_deg = biases.heading_bias_deg_per_m * length +
                            options.heading_noise_deg_per_sqrt_m * sqrt_length * heading_noise;
    const Eigen::Vector3d down_camera = true_poses[k].linear().transpose() * down_world;
    Eigen::Isometry3d noisy = Eigen::Isometry3d::Identity();
    noisy.linear() = Eigen::AngleAxisd(dpsi_deg * kDegToRad, down_camera.normalized()).toRotationMatrix() * step.linear();
    noisy.translation() = biases.scale_factor * step.translation() +
                          options.translation_noise_m_per_sqrt_m * sqrt_length * translation_noise;
    Eigen::Isometry3d next = odometry.back() * noisy;
    // Keep the rotation a rotation over thousands of products.
    next.linear() = Eigen::Quaterniond(next.linear()).normalized().toRotationMatrix();
    odometry.push_back(next);
  }
  return odometry;
}

OdometryDrift MeasureOdometryDrift(const std::vector<Eigen::Isometry3d>& true_poses,
                                   const std::vector<Eigen::Isometry3d>& odometry) {
  if (true_poses.empty() || true_poses.size() != odometry.size()) {
    throw InvalidArgumentError("odometry drift needs as many odometry poses as true poses, at least one (got " +
                               std::to_string(odometry.size()) + " and " + std::to_string(true_poses.size()) + ")");
  }
  const std::size_t n = true_poses.size();
  std::vector<double> along(n, 0.0);  // true distance travelled up to pose k
  for (std::size_t k = 1; k < n; ++k) {
    along[k] = along[k - 1] + (true_poses[k].translation() - true_poses[k - 1].translation()).norm();
  }
  OdometryDrift drift;
  drift.num_poses = static_cast<int>(n);
  drift.path_length_m = along.back();
  drift.final_position_error_m = (odometry.back().translation() - true_poses.back().translation()).norm();
  drift.final_position_error_percent =
      drift.path_length_m > 0.0 ? 100.0 * drift.final_position_error_m / drift.path_length_m : 0.0;

  constexpr std::size_t kStartStep = 10;  // the devkit's step between segment starts, frames
  double translation_sum = 0.0;
  double rotation_sum = 0.0;
  for (std::size_t first = 0; first < n; first += kStartStep) {
    for (int hundreds = 1; hundreds <= 8; ++hundreds) {
      const double length = 100.0 * hundreds;
      std::size_t last = first;
      while (last < n && !(along[last] > along[first] + length)) ++last;
      if (last == n) break;  // longer segments from this start do not fit either
      const Eigen::Isometry3d truth = true_poses[first].inverse() * true_poses[last];
      const Eigen::Isometry3d estimate = odometry[first].inverse() * odometry[last];
      const Eigen::Isometry3d error = estimate.inverse() * truth;
      translation_sum += error.translation().norm() / length;
      rotation_sum += Eigen::AngleAxisd(error.linear()).angle() / length;
      ++drift.num_segments;
    }
  }
  if (drift.num_segments == 0) {
    drift.segment_translation_error_percent = std::numeric_limits<double>::quiet_NaN();
    drift.segment_rotation_error_deg_per_m = std::numeric_limits<double>::quiet_NaN();
  } else {
    drift.segment_translation_error_percent = 100.0 * translation_sum / drift.num_segments;
    drift.segment_rotation_error_deg_per_m = rotation_sum / drift.num_segments / kDegToRad;
  }
  return drift;
}

}  // namespace loopdetect
