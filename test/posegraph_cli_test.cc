// loopdetect posegraph as a user runs it: on the shipped demo it writes posegraph.json with the
// fields and finite numbers and posegraph.png; bad arguments and datasets without true poses
// give clear errors.
#include <cmath>
#include <fstream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::Outcome;
using test::RunCli;
using test::Slurp;

const std::string kSource = LOOPDETECT_SOURCE_DIR;

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The number of `"key": number` at the top level of the json (NaN when absent or null).
double Number(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return std::nan("");
  return std::stod(m[1]);
}

TEST(PosegraphCli, WritesTheJsonAndThePlotOnTheDemo) {
  test::TempDir dir;
  const std::string out = dir.file("out");
  const Outcome o = RunCli("posegraph --config " + kSource + "/config/sample.yaml --dataset-root " + kSource +
                           "/data/kitti_demo --sequence 00 --set odometry.seed=3 --inject-false-loops 1 --out " + out);
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_TRUE(Contains(o.output, "ATE (SE(3) aligned, RMSE)")) << o.output;
  const std::string json = Slurp(out + "/posegraph.json");
  for (const char* key : {"ate_rmse_before_m", "ate_rmse_after_m", "ate_sim3_rmse_before_m", "ate_sim3_rmse_after_m",
                          "loops_used", "loops_rejected", "loops_injected", "injected_rejected", "seed", "iterations",
                          "initial_cost", "final_cost", "translation_percent", "rotation_deg_per_m"}) {
    const double v = Number(json, key);
    EXPECT_TRUE(std::isfinite(v)) << key << " in\n" << json.substr(0, 2000);
  }
  EXPECT_TRUE(Contains(json, "\"rpe_before\": {")) << json.substr(0, 2000);
  EXPECT_TRUE(Contains(json, "\"rpe_after\": {"));
  EXPECT_TRUE(Contains(json, "\"source\": \"simulated\""));
  EXPECT_EQ(Number(json, "seed"), 3.0);  // odometry.seed reached the simulation
  EXPECT_EQ(Number(json, "loops_injected"), 1.0);
  EXPECT_GT(Number(json, "loops_used"), 5.0);
  // Seed 3 draws a heading bias of 0.005 deg/m and a scale error of 0.4 %: the demo's odometry
  // drifts tens of metres, the detector's loops bring it down to metres (a seed whose drift is
  // mostly scale, such as 2 (1.5 %), stays: a monocular loop has no scale; README "Pose graph"),
  // and the injected loop is caught.
  EXPECT_GT(Number(json, "ate_rmse_before_m"), 5.0);
  EXPECT_LT(Number(json, "ate_rmse_after_m"), 0.5 * Number(json, "ate_rmse_before_m"));
  EXPECT_EQ(Number(json, "injected_rejected"), 1.0);
  // The plot is a PNG; run's outputs are there too.
  const std::string png = Slurp(out + "/posegraph.png");
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_FALSE(Slurp(out + "/loops.csv").empty());
}

TEST(PosegraphCli, BadArgumentsGiveClearErrors) {
  test::TempDir dir;
  const std::string config = " --config " + kSource + "/config/sample.yaml";
  Outcome o = RunCli("posegraph" + config);  // --out missing
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_TRUE(Contains(o.output, "--out is required")) << o.output;
  o = RunCli("posegraph" + config + " --inject-false-loops -1 --out " + dir.file("a"));
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_TRUE(Contains(o.output, "--inject-false-loops")) << o.output;
  o = RunCli("posegraph" + config + " --loss tukey --out " + dir.file("b"));
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_TRUE(Contains(o.output, "unknown pose-graph loss 'tukey' (none, huber, cauchy)")) << o.output;
  o = RunCli("posegraph" + config + " --loop-rotation-sigma-deg 0 --out " + dir.file("c"));
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_TRUE(Contains(o.output, "loop_rotation_sigma_deg must be > 0")) << o.output;
  o = RunCli("posegraph --config " + dir.file("missing.yaml") + " --out " + dir.file("d"));
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_TRUE(Contains(o.output, "missing.yaml")) << o.output;
  // A folder of images without poses: no true poses to measure against.
  std::ofstream(dir.file("folder.yaml")) << "dataset:\n  type: folder\n  root: " << test::DataPath("fixtures/folder/plain")
                                         << "\nindex:\n  method: hashbow\n";
  o = RunCli("posegraph --config " + dir.file("folder.yaml") + " --out " + dir.file("e"));
  // (the simulated odometry needs them first; the dataset says so)
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_TRUE(Contains(o.output, "needs the frames' true poses with orientation")) << o.output;
}

}  // namespace
}  // namespace loopdetect
