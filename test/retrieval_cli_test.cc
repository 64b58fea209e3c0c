// `loopdetect retrieval` on the shipped UKBench sample (test/data/ukbench56: 14 objects x 4 views,
// 320x240) as a user runs it: scores, output files, exit codes.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::TempDir;
using test::WriteText;

// The number after "key": in a JSON text; NaN when the key is missing.
double JsonValue(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

TEST(RetrievalCli, FindsTheOtherViewsOfMostObjectsInTheShippedSample) {
  TempDir dir;
  const std::string images = test::DataPath("ukbench56");
  const test::CliOutcome o = test::RunCli("retrieval --images " + images + " --gt " + images + "/groups.tsv --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("no --vocab given: training"), std::string::npos) << o.output;
  const std::string json = test::ReadText(dir.file("out/retrieval.json"));
  EXPECT_EQ(JsonValue(json, "images"), 56);
  EXPECT_EQ(JsonValue(json, "queries"), 56);
  // Measured with this default (k=10, L=4, 1000 ORB, seed 0): top-1 0.982, N-S 3.68; seeds 0-4
  // gave top-1 0.946-0.982 and N-S 3.66-3.73. The floors leave room for other platforms' ORB / k-means.
  EXPECT_GE(JsonValue(json, "top1_accuracy"), 0.90) << json;
  EXPECT_GE(JsonValue(json, "ns_score"), 3.4) << json;
  EXPECT_GE(JsonValue(json, "map"), 0.85) << json;
  EXPECT_LE(JsonValue(json, "ns_score"), 4.0) << json;
  const std::string csv = test::ReadText(dir.file("out/ranking.csv"));
  EXPECT_EQ(csv.rfind("query,rank,image,score\n", 0), 0u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 56 * 55);  // every other image, every query
  EXPECT_NE(csv.find("\nukbench00000.jpg,1,"), std::string::npos);
  EXPECT_EQ(csv.find("ukbench00000.jpg,1,ukbench00000.jpg"), std::string::npos);  // never itself
}

TEST(RetrievalCli, MissingFilesExitWithOneAndNameTheFile) {
  TempDir dir;
  const std::string images = test::DataPath("ukbench");
  test::CliOutcome o = test::RunCli("retrieval --images " + images + " --gt " + dir.file("none.tsv"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find(dir.file("none.tsv")), std::string::npos) << o.output;
  WriteText(dir.file("groups.tsv"), "image\tgroup_id\nukbench00000.jpg\t0\nukbench00099.jpg\t0\n");
  o = test::RunCli("retrieval --images " + images + " --gt " + dir.file("groups.tsv"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("ukbench00099.jpg: no such image (listed on " + dir.file("groups.tsv") + ":3)"), std::string::npos)
      << o.output;
  std::string eight = "image\tgroup_id\n";
  for (int i = 0; i < 8; ++i) eight += "ukbench0000" + std::to_string(i) + ".jpg\t" + std::to_string(i / 4) + "\n";
  WriteText(dir.file("eight.tsv"), eight);
  o = test::RunCli("retrieval --images " + images + " --gt " + dir.file("eight.tsv") + " --vocab " + dir.file("v.ldv"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find(dir.file("v.ldv")), std::string::npos) << o.output;
}

TEST(RetrievalCli, MissingArgumentsExitWithTwo) {
  const test::CliOutcome o = test::RunCli("retrieval --images " + test::DataPath("ukbench"));
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_NE(o.output.find("--gt is required"), std::string::npos) << o.output;
  EXPECT_EQ(test::RunCli("retrieval --images " + test::DataPath("ukbench") + " --gt " + test::DataPath("ukbench56/groups.tsv") +
                         " --features 0").exit_code,
            2);
}

}  // namespace
}  // namespace loopdetect
