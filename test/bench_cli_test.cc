// `loopdetect bench detector --dloopdetector-times`: the comparison with DLoopDetector's own
// per-frame times, and the errors for a bad times file.
#include <string>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::TempDir;
using test::WriteText;

const std::string kSource = LOOPDETECT_SOURCE_DIR;

// bench detector on the first 20 demo frames, a 20-frame database, a few queries.
std::string DemoBench(const std::string& more) {
  return "bench detector --config " + kSource + "/config/sample.yaml --vocab " + kSource +
         "/data/kitti_demo/vocabulary.ldv --max-frames 20 --database-sizes 20 --queries 3 " + more;
}

std::string TimesCsv(int frames, const std::string& orb, const std::string& detect) {
  std::string csv = "frame,status,match,candidate,orb_ms,detect_ms\n";
  for (int i = 0; i < frames; ++i) csv += std::to_string(i) + ",CLOSE_MATCHES_ONLY,-1,-1," + orb + "," + detect + "\n";
  return csv;
}

TEST(BenchDetectorCli, PrintsTheSpeedUpAgainstDLoopDetectorsMedians) {
  TempDir dir;
  // Medians 2 + 8 ms: DLoopDetector takes 5 times its ORB (one odd row does not move a median).
  std::string csv = TimesCsv(19, "2.0", "8.0");
  csv += "19,LOOP_DETECTED,3,3,40.0,90.0\n";
  WriteText(dir.file("times.csv"), csv);
  const test::CliOutcome o = test::RunCli(DemoBench("--dloopdetector-times " + dir.file("times.csv")));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("DLoopDetector: ORB 2.00 + detection 8.00 ms a frame  = 5.00 x its ORB"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("faster per frame"), std::string::npos) << o.output;
}

TEST(BenchDetectorCli, ABadTimesFileIsAnErrorNamingItBeforeAnyWork) {
  TempDir dir;
  WriteText(dir.file("no_column.csv"), "frame,orb_ms\n0,2.0\n");
  test::CliOutcome o = test::RunCli(DemoBench("--dloopdetector-times " + dir.file("no_column.csv")));
  EXPECT_NE(o.exit_code, 0);
  EXPECT_NE(o.output.find(dir.file("no_column.csv") + ":1: no column detect_ms in the header"), std::string::npos) << o.output;

  WriteText(dir.file("bad_number.csv"), TimesCsv(5, "2.0", "8.0") + "5,x,-1,-1,fast,8.0\n");
  o = test::RunCli(DemoBench("--dloopdetector-times " + dir.file("bad_number.csv")));
  EXPECT_NE(o.exit_code, 0);
  EXPECT_NE(o.output.find(dir.file("bad_number.csv") + ":7:"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("orb_ms"), std::string::npos) << o.output;

  WriteText(dir.file("short.csv"), TimesCsv(12, "2.0", "8.0"));
  o = test::RunCli(DemoBench("--dloopdetector-times " + dir.file("short.csv")));
  EXPECT_NE(o.exit_code, 0);
  EXPECT_NE(o.output.find("12 frames, the dataset has 20"), std::string::npos) << o.output;
  EXPECT_EQ(o.output.find("per-frame cost"), std::string::npos) << o.output;  // refused before the work
}

}  // namespace
}  // namespace loopdetect
