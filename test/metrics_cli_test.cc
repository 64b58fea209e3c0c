// metrics.json of `loopdetect run` on the shipped demo against a recomputation from loops.csv and
// the demo's own pose and times files alone: the false loops by distance band and the error of
// the loops' relative poses (which loops.csv must hold enough of to recompute).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::RunCli;
using test::Slurp;

const std::string kSource = LOOPDETECT_SOURCE_DIR;
constexpr double kPi = 3.14159265358979323846;

struct Pose {
  Eigen::Matrix3d r;  // camera to world
  Eigen::Vector3d c;  // camera centre
};

std::vector<Pose> ReadKittiPoses(const std::string& path) {
  std::vector<Pose> poses;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::istringstream s(line);
    double v[12];
    for (double& x : v) s >> x;
    Pose p;
    p.r << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    p.c << v[3], v[7], v[11];
    poses.push_back(p);
  }
  return poses;
}

std::vector<double> ReadNumbers(const std::string& path) {
  std::vector<double> values;
  std::ifstream in(path);
  for (double x; in >> x;) values.push_back(x);
  return values;
}

// loops.csv as rows of named cells.
std::vector<std::map<std::string, std::string>> ReadLoopsCsv(const std::string& text, std::vector<std::string>* header) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  std::istringstream h(line);
  for (std::string c; std::getline(h, c, ',');) header->push_back(c);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::istringstream cells(line);
    std::map<std::string, std::string> row;
    std::size_t k = 0;
    for (std::string c; std::getline(cells, c, ','); ++k) row[k < header->size() ? (*header)[k] : "?"] = c;
    EXPECT_EQ(k, header->size()) << line;
    rows.push_back(row);
  }
  return rows;
}

// The number after the keys `path`, each searched after the previous one.
double JsonAt(const std::string& json, const std::vector<std::string>& path) {
  std::size_t at = 0;
  for (const std::string& key : path) {
    at = json.find("\"" + key + "\": ", at);
    if (at == std::string::npos) return -1e9;
    at += key.size() + 4;
  }
  return std::stod(json.substr(at));
}

// numpy's default quantile of unsorted values.
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double rank = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(rank);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (rank - static_cast<double>(lo));
}

// The demo with DLoopDetector's decision settings, which leave false loops on it (the shipped
// settings leave none).
TEST(MetricsCli, BandsAndPoseErrorsOfTheDemoAgreeWithARecomputationFromLoopsCsv) {
  test::TempDir dir;
  const std::string root = kSource + "/data/kitti_demo";
  const test::Outcome o =
      RunCli("run --config " + kSource + "/config/sample.yaml --dataset-root " + root +
             " --set detector.k=3 --set detector.verify_candidates=1 --set verification.min_inliers=12 --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  std::vector<std::string> header;
  const auto rows = ReadLoopsCsv(Slurp(dir.file("out/loops.csv")), &header);
  ASSERT_GE(header.size(), 46u);
  const std::vector<std::string> tail(header.end() - 37, header.end() - 21);
  EXPECT_EQ(tail, (std::vector<std::string>{"rotation_deg", "rotation_qw", "rotation_qx", "rotation_qy", "rotation_qz",
                                            "localisation_views", "loop_distance", "path_offset", "has_metric_pose",
                                            "metric_tx", "metric_ty", "metric_tz", "metric_qw", "metric_qx", "metric_qy",
                                            "metric_qz"}));
  // Then the metric pose's covariance, its upper triangle row by row.
  EXPECT_EQ(header[header.size() - 21], "metric_cov_rx_rx");
  EXPECT_EQ(header[header.size() - 16], "metric_cov_rx_tz");
  EXPECT_EQ(header[header.size() - 15], "metric_cov_ry_ry");
  EXPECT_EQ(header.back(), "metric_cov_tz_tz");

  // The ground truth as the README states it: 4 m, 10 s, 25 m driven.
  const std::vector<Pose> poses = ReadKittiPoses(root + "/poses/00.txt");
  const std::vector<double> times = ReadNumbers(root + "/sequences/00/times.txt");
  ASSERT_EQ(poses.size(), rows.size());
  ASSERT_EQ(times.size(), rows.size());
  std::vector<double> travelled = {0.0};
  for (std::size_t k = 1; k < poses.size(); ++k) travelled.push_back(travelled.back() + (poses[k].c - poses[k - 1].c).norm());

  int tp = 0, fp = 0;
  int bands[4] = {0, 0, 0, 0};  // (4, 6], (6, 10], (10, 25], > 25 m
  std::vector<double> rotation_tp, rotation_all, translation_tp, translation_all;
  for (const auto& row : rows) {
    if (row.at("status") != "loop") continue;
    const auto q = static_cast<std::size_t>(std::stoi(row.at("frame")));
    const auto m = static_cast<std::size_t>(std::stoi(row.at("match")));
    const double d = (poses[q].c - poses[m].c).norm();
    const bool eligible = times[q] - times[m] >= 10.0 && travelled[q] - travelled[m] >= 25.0;
    const bool true_loop = eligible && d <= 4.0;
    if (true_loop) ++tp;
    if (eligible && !true_loop) {
      ++fp;
      ++bands[d <= 6.0 ? 0 : d <= 10.0 ? 1 : d <= 25.0 ? 2 : 3];
    }
    if (row.at("has_pose") != "1") continue;
    // The pose from the new columns: R from its quaternion, t = -R c from the match centre.
    const Eigen::Matrix3d r = Eigen::Quaterniond(std::stod(row.at("rotation_qw")), std::stod(row.at("rotation_qx")),
                                                 std::stod(row.at("rotation_qy")), std::stod(row.at("rotation_qz")))
                                  .normalized()
                                  .toRotationMatrix();
    const Eigen::Vector3d centre(std::stod(row.at("match_center_x")), std::stod(row.at("match_center_y")),
                                 std::stod(row.at("match_center_z")));
    const Eigen::Vector3d t = -(r * centre);
    const Eigen::Matrix3d r_gt = poses[m].r.transpose() * poses[q].r;
    const Eigen::Vector3d t_gt = poses[m].r.transpose() * (poses[q].c - poses[m].c);
    const double rotation = std::acos(std::clamp(((r * r_gt.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / kPi;
    rotation_all.push_back(rotation);
    if (true_loop) rotation_tp.push_back(rotation);
    if (t_gt.norm() < 1e-6) continue;
    const double translation = std::acos(std::clamp(t.normalized().dot(t_gt.normalized()), -1.0, 1.0)) * 180.0 / kPi;
    translation_all.push_back(translation);
    if (true_loop) translation_tp.push_back(translation);
  }
  ASSERT_GT(fp, 0) << "the check needs false loops";
  ASSERT_GT(tp, 0);
  const std::string metrics = Slurp(dir.file("out/metrics.json"));
  EXPECT_EQ(JsonAt(metrics, {"tp"}), tp);
  EXPECT_EQ(JsonAt(metrics, {"fp"}), fp);
  EXPECT_EQ(JsonAt(metrics, {"fp_by_distance", "radius_to_6m"}), bands[0]) << metrics;
  EXPECT_EQ(JsonAt(metrics, {"fp_by_distance", "from_6_to_10m"}), bands[1]);
  EXPECT_EQ(JsonAt(metrics, {"fp_by_distance", "from_10_to_25m"}), bands[2]);
  EXPECT_EQ(JsonAt(metrics, {"fp_by_distance", "beyond_25m"}), bands[3]);
  EXPECT_EQ(JsonAt(metrics, {"fp_by_distance", "unknown"}), 0);

  // Tolerances: the file's 6 (quaternion) and 4 (match centre) decimals, KITTI's 7 digits.
  struct Set {
    const char* key;
    const std::vector<double>* rotation;
    const std::vector<double>* translation;
  };
  for (const Set& s : {Set{"true_loops", &rotation_tp, &translation_tp}, Set{"all_loops", &rotation_all, &translation_all}}) {
    ASSERT_FALSE(s.rotation->empty()) << s.key;
    ASSERT_FALSE(s.translation->empty()) << s.key;
    EXPECT_EQ(JsonAt(metrics, {"pose_error", s.key, "rotation_deg", "count"}), static_cast<double>(s.rotation->size()));
    EXPECT_NEAR(JsonAt(metrics, {"pose_error", s.key, "rotation_deg", "median"}), Quantile(*s.rotation, 0.5), 0.01) << s.key;
    EXPECT_NEAR(JsonAt(metrics, {"pose_error", s.key, "rotation_deg", "p90"}), Quantile(*s.rotation, 0.9), 0.01) << s.key;
    EXPECT_EQ(JsonAt(metrics, {"pose_error", s.key, "translation_direction_deg", "count"}),
              static_cast<double>(s.translation->size()));
    EXPECT_NEAR(JsonAt(metrics, {"pose_error", s.key, "translation_direction_deg", "median"}), Quantile(*s.translation, 0.5),
                0.05)
        << s.key;
    EXPECT_NEAR(JsonAt(metrics, {"pose_error", s.key, "translation_direction_deg", "p90"}), Quantile(*s.translation, 0.9),
                0.05)
        << s.key;
  }
  EXPECT_EQ(JsonAt(metrics, {"pose_error", "all_loops", "loops"}), tp + fp + JsonAt(metrics, {"ignored"}));

  // The run summary and report.md show the same bands.
  const std::string bands_line = "FP by distance:  4-6 m " + std::to_string(bands[0]) + "  6-10 m " + std::to_string(bands[1]) +
                                 "  10-25 m " + std::to_string(bands[2]) + "  > 25 m " + std::to_string(bands[3]) + "  unknown 0";
  EXPECT_NE(o.output.find(bands_line), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("pose error of TP loops"), std::string::npos) << o.output;
  const std::string report = Slurp(dir.file("out/report.md"));
  EXPECT_NE(report.find("| 4-6 m | 6-10 m | 10-25 m | > 25 m | unknown |\n|---|---|---|---|---|\n| " + std::to_string(bands[0]) +
                        " | " + std::to_string(bands[1]) + " | " + std::to_string(bands[2]) + " | " + std::to_string(bands[3]) +
                        " | 0 |"),
            std::string::npos)
      << report;
  EXPECT_NE(report.find("| true positives | " + std::to_string(tp) + " |"), std::string::npos) << report;
}

}  // namespace
}  // namespace loopdetect
