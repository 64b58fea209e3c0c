// loopdetect odometry simulate: drifting odometry from true poses (odometry_simulation.h), written
// as KITTI pose lines for dataset.odometry_file, and how far it drifts.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <ostream>

#include "loopdetect/core/file_util.h"
#include "loopdetect/dataset.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/odometry_simulation.h"
#include "loopdetect/pose_formats.h"
#include "tools/commands.h"

namespace loopdetect::cli {
namespace {

struct SimulateArgs {
  std::string poses;
  std::string pose_format = "kitti";
  std::string times;
  double pose_time_tolerance_s = DatasetOptions{}.pose_time_tolerance_s;
  OdometrySimulationOptions options;
  std::string out;
};

Eigen::Isometry3d ToIsometry(const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = orientation.toRotationMatrix();
  pose.translation() = position;
  return pose;
}

// The true poses in frame order: the file's rows, or (TUM with --times) the trajectory at each
// time, interpolated as the dataset reader does for dataset.poses_file.
std::vector<Eigen::Isometry3d> ReadTruePoses(const SimulateArgs& args) {
  const PoseFormat format = ParsePoseFormat(args.pose_format);
  if (format == PoseFormat::kCsv) throw InvalidArgumentError("--pose-format must be kitti or tum (CSV has no orientation)");
  if (format == PoseFormat::kKitti && !args.times.empty()) {
    throw InvalidArgumentError("--times goes with --pose-format tum (KITTI poses are one per frame already)");
  }
  const std::vector<PoseSample> samples = ReadPoses(args.poses, format);
  if (samples.empty()) throw FormatError(args.poses + ": no poses (the file has no data line)");
  for (const PoseSample& s : samples) {
    if (!s.has_orientation) {
      throw FormatError(internal::AtLine(args.poses, s.line, "pose without an orientation (a 3x3 block that is no "
                                                             "rotation, or a zero quaternion)"));
    }
  }
  std::vector<Eigen::Isometry3d> poses;
  if (args.times.empty()) {
    for (const PoseSample& s : samples) poses.push_back(ToIsometry(s.position, s.orientation));
    return poses;
  }
  const std::vector<double> times = ReadTimes(args.times);
  if (times.empty()) throw FormatError(args.times + ": no times (one line per frame expected)");
  std::vector<Frame> frames(times.size());
  for (std::size_t k = 0; k < times.size(); ++k) frames[k].timestamp_s = times[k];
  std::vector<std::string> warnings;
  internal::AssignPositionsByTime(samples, args.poses, args.pose_time_tolerance_s, &frames, &warnings);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (!frames[k].has_position) {
      throw FormatError(args.times + ": frame " + std::to_string(k) + " (" + internal::FormatNumber(times[k]) +
                        " s) has no pose in " + args.poses + " within " + internal::FormatNumber(args.pose_time_tolerance_s) +
                        " s (--pose-time-tolerance); every output line needs one");
    }
    poses.push_back(ToIsometry(frames[k].position, frames[k].orientation));
  }
  return poses;
}

void WriteKittiLines(std::ostream& out, const std::vector<Eigen::Isometry3d>& poses) {
  char buffer[32];
  for (const Eigen::Isometry3d& pose : poses) {
    const Eigen::Matrix<double, 3, 4> m = pose.matrix().topRows<3>();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        std::snprintf(buffer, sizeof(buffer), "%.17g", m(r, c));  // round-trips every double
        out << (r == 0 && c == 0 ? "" : " ") << buffer;
      }
    }
    out << "\n";
  }
}

std::string Fixed(double value, int decimals) {
  if (!std::isfinite(value)) return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

int RunSimulate(const SimulateArgs& args) {
  args.options.Check();
  const std::vector<Eigen::Isometry3d> truth = ReadTruePoses(args);
  const OdometryBiases biases = DrawOdometryBiases(args.options);
  const std::vector<Eigen::Isometry3d> odometry = SimulateOdometry(truth, args.options, biases);
  internal::WriteFileAtomically(args.out, [&](std::ostream& out) { WriteKittiLines(out, odometry); });
  const OdometryDrift drift = MeasureOdometryDrift(truth, odometry);
  std::cout << "odometry: " << drift.num_poses << " poses, true path " << Fixed(drift.path_length_m, 1)
            << " m; seed " << args.options.seed << ": scale factor " << Fixed(biases.scale_factor, 5)
            << ", heading bias " << Fixed(biases.heading_bias_deg_per_m, 5) << " deg/m\n";
  std::cout << "final position error: " << Fixed(drift.final_position_error_m, 2) << " m ("
            << Fixed(drift.final_position_error_percent, 2) << " % of the path)\n";
  if (drift.num_segments > 0) {
    std::cout << "KITTI segment error (100..800 m, " << drift.num_segments << " segments): translation "
              << Fixed(drift.segment_translation_error_percent, 3) << " %, rotation "
              << Fixed(drift.segment_rotation_error_deg_per_m, 5) << " deg/m\n";
  } else {
    std::cout << "KITTI segment error: n/a (the path is shorter than 100 m)\n";
  }
  std::cout << "wrote " << args.out << "\n";
  return kExitOk;
}

}  // namespace

void AddOdometryCommand(CLI::App& app, Action* action) {
  CLI::App* odometry = app.add_subcommand("odometry", "Odometry for experiments");
  odometry->require_subcommand(1);

  auto args = std::make_shared<SimulateArgs>();
  CLI::App* simulate = odometry->add_subcommand(
      "simulate", "Drifting odometry from true poses (seeded scale error, heading drift, noise) as KITTI pose lines");
  simulate->add_option("--poses", args->poses, "True camera-to-world poses (KITTI 3x4 lines, or TUM)")->required();
  simulate->add_option("--pose-format", args->pose_format, "kitti or tum")->capture_default_str();
  simulate->add_option("--times", args->times,
                       "TUM only: one time (s) per output line; the trajectory is interpolated at them (default: one "
                       "line per TUM row)");
  simulate->add_option("--pose-time-tolerance", args->pose_time_tolerance_s,
                       "TUM with --times: largest gap to a trajectory sample, s")->capture_default_str();
  simulate->add_option("--seed", args->options.seed, "Seed of the biases and the noise")->capture_default_str();
  simulate->add_option("--scale-error", args->options.scale_error,
                       "Std. dev. of the scale factor's deviation from 1")->capture_default_str();
  simulate->add_option("--heading-drift-deg-per-m", args->options.heading_drift_deg_per_m,
                       "Std. dev. of the heading bias, deg/m")->capture_default_str();
  simulate->add_option("--heading-noise-deg-per-sqrt-m", args->options.heading_noise_deg_per_sqrt_m,
                       "Heading random walk, deg/sqrt(m)")->capture_default_str();
  simulate->add_option("--translation-noise-m-per-sqrt-m", args->options.translation_noise_m_per_sqrt_m,
                       "Translation random walk per axis, m/sqrt(m)")->capture_default_str();
  simulate->add_option("--out", args->out, "Output file, KITTI 3x4 camera-to-world lines (written atomically)")->required();
  simulate->callback([action, args] { *action = [args] { return RunSimulate(*args); }; });
}

}  // namespace loopdetect::cli
