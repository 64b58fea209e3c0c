// The loopdetect tool as a user runs it: exit codes, messages and output files.
#include <cstdio>
#include <algorithm>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::Outcome;
using test::RunCli;
using test::Slurp;

const std::string kSource = LOOPDETECT_SOURCE_DIR;

TEST(Cli, BadArgumentsPrintUsageAndExitWithTwo) {
  EXPECT_EQ(RunCli("").exit_code, 2);
  const Outcome o = RunCli("vocab train --k 5");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.output.find("--images is required"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("Usage"), std::string::npos);
  EXPECT_EQ(RunCli("run --config " + kSource + "/config/sample.yaml").exit_code, 2);  // --out missing
  EXPECT_EQ(RunCli("--help").exit_code, 0);
}

TEST(Cli, BadFilesNameTheFileAndExitWithOne) {
  test::TempDir dir;
  Outcome o = RunCli("vocab info " + dir.file("missing.ldv"));
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.output.find(dir.file("missing.ldv")), std::string::npos) << o.output;
  std::ofstream(dir.file("bad.yaml")) << "detector:\n  alpha: high\n  no_such_key: 1\n";
  o = RunCli("run --config " + dir.file("bad.yaml") + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.output.find("detector.alpha: expected a finite number"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("detector.no_such_key: unknown key"), std::string::npos) << o.output;
}

TEST(Cli, VocabTrainConvertAndInfoAgree) {
  test::TempDir dir;
  Outcome o = RunCli("vocab train --images " + test::DataPath("ukbench") + " --k 6 --levels 3 --seed 1 --out " + dir.file("v.ldv"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  ASSERT_EQ(RunCli("vocab convert " + dir.file("v.ldv") + " " + dir.file("v.txt")).exit_code, 0);
  const Outcome a = RunCli("vocab info " + dir.file("v.ldv"));
  const Outcome b = RunCli("vocab info " + dir.file("v.txt"));
  ASSERT_EQ(a.exit_code, 0);
  auto words = [](const std::string& s) { return s.substr(s.find("words: "), s.find('\n', s.find("words: ")) - s.find("words: ")); };
  EXPECT_EQ(words(a.output), words(b.output));
  EXPECT_NE(a.output.find("k: 6\n"), std::string::npos);
}

// `vocab info` reads a .ldv file's header only (fast on 1M words) and says that the checksum is
// not verified; --full loads it. A flipped payload byte shows the difference.
TEST(Cli, VocabInfoReadsTheHeaderAndSaysTheChecksumIsNotVerified) {
  test::TempDir dir;
  Outcome o = RunCli("vocab train --images " + test::DataPath("ukbench") + " --k 5 --levels 2 --seed 1 --out " + dir.file("v.ldv"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const Outcome header = RunCli("vocab info " + dir.file("v.ldv"));
  ASSERT_EQ(header.exit_code, 0) << header.output;
  EXPECT_NE(header.output.find("k: 5\nL: 2\n"), std::string::npos) << header.output;
  EXPECT_NE(header.output.find("(stored, NOT verified)"), std::string::npos) << header.output;
  const Outcome full = RunCli("vocab info --full " + dir.file("v.ldv"));
  ASSERT_EQ(full.exit_code, 0) << full.output;
  EXPECT_NE(full.output.find("integrity: file checksum verified, tree validated"), std::string::npos) << full.output;
  auto line = [](const std::string& s, const std::string& key) { return s.substr(s.find(key), s.find('\n', s.find(key)) - s.find(key)); };
  EXPECT_EQ(line(header.output, "words: "), line(full.output, "words: "));
  EXPECT_EQ(line(header.output, "nodes: "), line(full.output, "nodes: "));
  std::string bytes = Slurp(dir.file("v.ldv"));
  bytes[64 + 5] ^= 0x10;  // a descriptor bit of the root, inside the checksummed payload
  std::ofstream(dir.file("v.ldv"), std::ios::binary | std::ios::trunc) << bytes;
  EXPECT_EQ(RunCli("vocab info " + dir.file("v.ldv")).exit_code, 0);
  const Outcome corrupt = RunCli("vocab info --full " + dir.file("v.ldv"));
  EXPECT_EQ(corrupt.exit_code, 1);
  EXPECT_NE(corrupt.output.find("checksum mismatch"), std::string::npos) << corrupt.output;
  // A header that disagrees with the file size is caught without --full.
  std::ofstream(dir.file("v.ldv"), std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() - 9);
  const Outcome cut = RunCli("vocab info " + dir.file("v.ldv"));
  EXPECT_EQ(cut.exit_code, 1);
  EXPECT_NE(cut.output.find("does not match the file size"), std::string::npos) << cut.output;
}

TEST(Cli, RunOnTheShippedDemoWritesLoopsMetricsAndTiming) {
  test::TempDir dir;
  const Outcome o = RunCli("run --config " + kSource + "/config/sample.yaml --dataset-root " + kSource +
                           "/data/kitti_demo --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("precision"), std::string::npos);
  const std::string loops = Slurp(dir.file("out/loops.csv"));
  EXPECT_EQ(loops.rfind("frame,timestamp,status,match,score,nss,inliers", 0), 0u);
  EXPECT_EQ(std::count(loops.begin(), loops.end(), '\n'), 414);  // header + 413 frames
  const std::string metrics = Slurp(dir.file("out/metrics.json"));
  for (const char* key : {"\"tp\"", "\"fp\"", "\"fn\"", "\"precision\"", "\"recall\"", "\"f1\"", "\"frames\"", "\"gt_loop_frames\": 61"})
    EXPECT_NE(metrics.find(key), std::string::npos) << key;
  const std::string timing = Slurp(dir.file("out/timing.json"));
  for (const char* key : {"features", "transform", "query", "islands_temporal", "verification", "total", "median_ms", "p95_ms"})
    EXPECT_NE(timing.find(key), std::string::npos) << key;
  EXPECT_FALSE(Slurp(dir.file("out/config.yaml")).empty());
}

// index.method hbst / hashbow with no vocabulary file: no training pass, the first frames are
// already processed by the detector, no vocabulary.ldv written, the method in the saved config.
TEST(Cli, OnlineMethodsRunWithoutAVocabulary) {
  for (const char* method : {"hbst", "hashbow"}) {
    test::TempDir dir;
    const Outcome o = RunCli("run --config " + kSource + "/config/sample.yaml --set vocabulary.file= --set index.method=" + method +
                             " --set dataset.max_frames=60 --out " + dir.file("out"));
    ASSERT_EQ(o.exit_code, 0) << o.output;
    EXPECT_EQ(o.output.find("training"), std::string::npos) << o.output;
    EXPECT_FALSE(std::ifstream(dir.file("out/vocabulary.ldv")).good()) << method;
    const std::string loops = Slurp(dir.file("out/loops.csv"));
    EXPECT_EQ(std::count(loops.begin(), loops.end(), '\n'), 61);
    EXPECT_NE(Slurp(dir.file("out/config.yaml")).find(std::string("method: ") + method), std::string::npos);
  }
}

TEST(Cli, HashBowBitsTrainedByTheCliDriveARun) {
  test::TempDir dir;
  Outcome o = RunCli("vocab hashbow-bits --images " + test::DataPath("ukbench") + " --bits 10 --tables 2 --out " + dir.file("b.ldhb"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("bits_per_table: 10\ntables: 2\n"), std::string::npos) << o.output;
  const std::string run = "run --config " + kSource + "/config/sample.yaml --set dataset.max_frames=30 --set index.method=hashbow" +
                          " --set index.hashbow.bit_selection=trained --set index.hashbow.bits_file=" + dir.file("b.ldhb");
  o = RunCli(run + " --set index.hashbow.bits=10 --set index.hashbow.num_tables=2 --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 0) << o.output;
  o = RunCli(run + " --out " + dir.file("out2"));  // the default 20 x 2 asked, the file holds 10 x 2
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_NE(o.output.find(dir.file("b.ldhb")), std::string::npos) << o.output;
  o = RunCli("run --config " + kSource + "/config/sample.yaml --set index.method=hashbow --set index.hashbow.bits=30 --out " + dir.file("o3"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("index: hashbow.bits"), std::string::npos) << o.output;
}

}  // namespace
}  // namespace loopdetect
