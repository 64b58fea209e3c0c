// A sweep must give, for every setting, exactly what a single run with that setting gives.
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

int RunTool(const std::string& arguments) { return test::RunCli(arguments).exit_code; }

using test::Slurp;

int JsonInt(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  return at == std::string::npos ? -1 : std::stoi(json.substr(at + key.size() + 4));
}

const std::string kSource = LOOPDETECT_SOURCE_DIR;

TEST(Sweep, EverySettingEqualsTheSingleRunWithThatSetting) {
  test::TempDir dir;
  const std::string common = "--config " + kSource + "/config/sample.yaml --dataset-root " + kSource + "/data/kitti_demo --cache " +
                             dir.file("cache");
  ASSERT_EQ(RunTool("sweep " + common + " --param detector.alpha=0.2,0.5 --param detector.confirm_window=0,3 --out " +
                dir.file("sweep")),
            0);
  std::istringstream pr(Slurp(dir.file("sweep/pr.csv")));
  std::string line;
  std::getline(pr, line);
  EXPECT_EQ(line, "detector.alpha,detector.confirm_window,tp,fp,fn,precision,recall,f1");
  int rows = 0;
  while (std::getline(pr, line)) {
    std::stringstream cells(line);
    std::string alpha, inliers, tp, fp, fn;
    std::getline(cells, alpha, ',');
    std::getline(cells, inliers, ',');
    std::getline(cells, tp, ',');
    std::getline(cells, fp, ',');
    std::getline(cells, fn, ',');
    const std::string out = dir.file("run" + std::to_string(rows));
    ASSERT_EQ(RunTool("run " + common + " --set detector.alpha=" + alpha + " --set detector.confirm_window=" + inliers + " --out " + out), 0);
    const std::string metrics = Slurp(out + "/metrics.json");
    EXPECT_EQ(JsonInt(metrics, "tp"), std::stoi(tp)) << line;
    EXPECT_EQ(JsonInt(metrics, "fp"), std::stoi(fp)) << line;
    EXPECT_EQ(JsonInt(metrics, "fn"), std::stoi(fn)) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 4);
  const std::string summary = Slurp(dir.file("sweep/summary.json"));
  for (const char* key : {"best_recall_at_full_precision", "best_f1_setting", "area_under_pr_curve"})
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  for (const char* file : {"pr.png", "trajectory.png", "report.md"}) EXPECT_FALSE(Slurp(dir.file(std::string("sweep/") + file)).empty()) << file;
}

TEST(Sweep, FeatureAndVocabularyKeysCannotBeSweptAndBadRangesAreUsageErrors) {
  test::TempDir dir;
  const std::string common = "sweep --config " + kSource + "/config/sample.yaml --out " + dir.file("o") + " --param ";
  EXPECT_EQ(RunTool(common + "features.num_features=500,1000"), 2);
  EXPECT_EQ(RunTool(common + "detector.alpha=0.5:0.1:0.1"), 2);
  EXPECT_EQ(RunTool(common + "detector.alpha=0.1:0.5:0"), 2);
  EXPECT_EQ(RunTool(common + "detector.no_such_key=1"), 1);
}

}  // namespace
}  // namespace loopdetect
