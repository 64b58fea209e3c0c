// `loopdetect run` with features other than ORB: a BRISK run trains and saves its LDKV
// vocabulary, reads it back to the same loops, and a vocabulary of another kind or a command of
// the ORB path only is refused with the reason.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

namespace fs = std::filesystem;
using test::Outcome;
using test::RunCli;
using test::Slurp;

const std::string kSource = LOOPDETECT_SOURCE_DIR;

std::string BriskRun(const std::string& out, const std::string& more = "") {
  return "run --config " + kSource + "/config/sample.yaml --out " + out +
         " --set features.type=brisk --set dataset.max_frames=120 --set vocabulary.k=6 --set vocabulary.levels=3 " + more;
}

TEST(CliFeatureTypes, BriskRunTrainsItsVocabularyAndReadsItBack) {
  test::TempDir dir;
  const Outcome trained = RunCli(BriskRun(dir.file("trained"), "--set vocabulary.file="));
  ASSERT_EQ(trained.exit_code, 0) << trained.output;
  EXPECT_NE(trained.output.find("brisk (512-bit binary), k=6, L=3"), std::string::npos) << trained.output;
  const std::string vocabulary = dir.file("trained") + "/vocabulary.ldkv";
  ASSERT_TRUE(fs::exists(vocabulary));
  EXPECT_FALSE(fs::exists(dir.file("trained") + "/vocabulary.ldv"));
  EXPECT_EQ(test::CountLines(Slurp(dir.file("trained") + "/loops.csv")), 121u);
  EXPECT_TRUE(fs::exists(dir.file("trained") + "/metrics.json"));

  const Outcome info = RunCli("vocab info " + vocabulary);
  EXPECT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("brisk (512-bit binary)"), std::string::npos) << info.output;

  // The saved file gives the same decisions as the training run.
  const Outcome loaded = RunCli(BriskRun(dir.file("loaded"), "--set vocabulary.file=" + vocabulary));
  ASSERT_EQ(loaded.exit_code, 0) << loaded.output;
  EXPECT_EQ(Slurp(dir.file("loaded") + "/loops.csv"), Slurp(dir.file("trained") + "/loops.csv"));

  // SIFT with the BRISK vocabulary: refused before any frame, naming the file and both kinds.
  const Outcome wrong = RunCli(BriskRun(dir.file("wrong"), "--set features.type=sift --set vocabulary.file=" + vocabulary));
  EXPECT_NE(wrong.exit_code, 0);
  EXPECT_NE(wrong.output.find(vocabulary), std::string::npos) << wrong.output;
  EXPECT_NE(wrong.output.find("brisk (512-bit binary)"), std::string::npos) << wrong.output;
  EXPECT_NE(wrong.output.find("sift"), std::string::npos) << wrong.output;
  EXPECT_FALSE(fs::exists(dir.file("wrong") + "/loops.csv"));

  // The shipped ORB vocabulary with BRISK: not a descriptor vocabulary.
  const Outcome orb_vocabulary = RunCli(BriskRun(dir.file("orbvoc")));
  EXPECT_NE(orb_vocabulary.exit_code, 0);
  EXPECT_NE(orb_vocabulary.output.find("LDKV"), std::string::npos) << orb_vocabulary.output;
}

TEST(CliFeatureTypes, CommandsOfTheOrbPathOnlyRefuseOtherTypes) {
  test::TempDir dir;
  const Outcome sweep = RunCli("sweep --config " + kSource + "/config/sample.yaml --out " + dir.file("sweep") +
                               " --set features.type=akaze --param detector.alpha=0.3,0.4");
  EXPECT_NE(sweep.exit_code, 0);
  EXPECT_NE(sweep.output.find("features.type akaze is not supported here"), std::string::npos) << sweep.output;
  const Outcome hbst = RunCli("run --config " + kSource + "/config/sample.yaml --out " + dir.file("hbst") +
                              " --set features.type=sift --set index.method=hbst");
  EXPECT_NE(hbst.exit_code, 0);
  EXPECT_NE(hbst.output.find("index.method: hbst indexes 256-bit ORB descriptors"), std::string::npos) << hbst.output;
}

}  // namespace
}  // namespace loopdetect
