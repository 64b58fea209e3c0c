// A sweep must give, for every setting, exactly what a single run with that setting gives.
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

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
  EXPECT_EQ(line, "detector.alpha,detector.confirm_window,tp,fp,fn,precision,recall,f1,"
                  "fp_radius_to_6m,fp_6_to_10m,fp_10_to_25m,fp_beyond_25m,fp_unknown");
  const char* const bands[] = {"radius_to_6m", "from_6_to_10m", "from_10_to_25m", "beyond_25m", "unknown"};
  int rows = 0;
  while (std::getline(pr, line)) {
    std::stringstream cells(line);
    std::vector<std::string> cell;
    for (std::string c; std::getline(cells, c, ',');) cell.push_back(c);
    ASSERT_EQ(cell.size(), 13u) << line;
    const std::string out = dir.file("run" + std::to_string(rows));
    ASSERT_EQ(RunTool("run " + common + " --set detector.alpha=" + cell[0] + " --set detector.confirm_window=" + cell[1] +
                      " --out " + out),
              0);
    const std::string metrics = Slurp(out + "/metrics.json");
    EXPECT_EQ(JsonInt(metrics, "tp"), std::stoi(cell[2])) << line;
    EXPECT_EQ(JsonInt(metrics, "fp"), std::stoi(cell[3])) << line;
    EXPECT_EQ(JsonInt(metrics, "fn"), std::stoi(cell[4])) << line;
    int band_sum = 0;
    for (int b = 0; b < 5; ++b) {
      EXPECT_EQ(JsonInt(metrics, bands[b]), std::stoi(cell[8 + static_cast<std::size_t>(b)])) << line << " " << bands[b];
      band_sum += std::stoi(cell[8 + static_cast<std::size_t>(b)]);
    }
    EXPECT_EQ(band_sum, std::stoi(cell[3])) << line;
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
