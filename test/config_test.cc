#include "loopdetect/config.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "test/test_util.h"

namespace loopdetect {
namespace {

std::string Write(const test::TempDir& dir, const std::string& text) {
  const std::string path = dir.file("config.yaml");
  std::ofstream(path) << text;
  return path;
}

TEST(Config, ValuesFromTheFileAndOverridesAreApplied) {
  test::TempDir dir;
  const std::string path = Write(dir, "dataset:\n  type: kitti\n  root: /data/kitti\n  sequence: \"06\"\ndetector:\n  alpha: 0.45\n");
  const RunConfig c = LoadRunConfig(path, {"detector.k=2", "verification.min_inliers=20"});
  EXPECT_EQ(c.dataset.type, DatasetType::kKitti);
  EXPECT_EQ(c.dataset.root, "/data/kitti");
  EXPECT_EQ(c.dataset.sequence, "06");
  EXPECT_DOUBLE_EQ(c.detector.alpha, 0.45);
  EXPECT_EQ(c.detector.k, 2);
  EXPECT_EQ(c.detector.verification.min_inliers, 20);
  EXPECT_DOUBLE_EQ(c.ground_truth.radius_m, 4.0);  // default kept
}

TEST(Config, EveryUnknownKeyWrongTypeAndOutOfRangeValueIsListedAtOnce) {
  test::TempDir dir;
  const std::string path = Write(dir, "detector:\n  alpha: lots\n  k: -1\n  bogus: 3\nfeatures:\n  num_features: 0\n");
  try {
    LoadRunConfig(path, {"verification.ratio=2", "nope.key=1"});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos);
    EXPECT_NE(what.find("line 2: detector.alpha: expected a finite number"), std::string::npos) << what;
    EXPECT_NE(what.find("line 4: detector.bogus: unknown key"), std::string::npos) << what;
    EXPECT_NE(what.find("--set nope.key: unknown key"), std::string::npos) << what;
    EXPECT_NE(what.find("\n  detector: k must be >= 0 (got -1)"), std::string::npos) << what;
    EXPECT_NE(what.find("\n  features: num_features must be >= 1 (got 0)"), std::string::npos) << what;
    EXPECT_NE(what.find("\n  verification: ratio must be in (0, 1] (got 2.000000)"), std::string::npos) << what;
    EXPECT_GE(e.problems().size(), 6u);
  }
}

TEST(Config, YamlSyntaxErrorsAndMissingFilesAreReported) {
  test::TempDir dir;
  const std::string path = Write(dir, "detector: [unclosed\n");
  EXPECT_THROW(LoadRunConfig(path), ConfigError);
  EXPECT_THROW(LoadRunConfig(dir.file("missing.yaml")), IoError);
}

TEST(Config, DeeplyNestedYamlIsAConfigErrorNotACrash) {
  test::TempDir dir;
  const std::string path = Write(dir, "detector: " + std::string(5000, '[') + std::string(5000, ']') + "\n");
  try {
    LoadRunConfig(path);
    FAIL() << "loaded";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("line 1: YAML syntax error: nested too deeply"), std::string::npos) << e.what();
  }
}

TEST(Config, DumpedYamlLoadsBackToTheSameValues) {
  test::TempDir dir;
  RunConfig c = MakeRunConfig({"detector.alpha=0.123", "dataset.root=/x y/z", "vocabulary.scoring=l2", "verification.method=exhaustive"});
  const std::string path = Write(dir, ConfigToYaml(c));
  const RunConfig back = LoadRunConfig(path);
  for (const std::string& key : ConfigKeys()) EXPECT_EQ(GetConfigValue(back, key), GetConfigValue(c, key)) << key;
}

TEST(Config, RelativePathsInTheFileAreRelativeToItsFolderAndOverridesToTheWorkingDirectory) {
  test::TempDir dir;
  const std::string path = Write(dir, "dataset:\n  root: seq/kitti\nvocabulary:\n  file: ../voc.ldv\n");
  const RunConfig c = LoadRunConfig(path, {"dataset.poses_file=rel/poses.txt"});
  EXPECT_EQ(c.dataset.root, dir.path() + "/seq/kitti");
  EXPECT_EQ(c.vocabulary.file, std::filesystem::path(dir.path()).parent_path().string() + "/voc.ldv");
  EXPECT_EQ(c.dataset.poses_file, "rel/poses.txt");
  EXPECT_EQ(LoadRunConfig(Write(dir, "dataset:\n  root: /abs/path\n")).dataset.root, "/abs/path");
}

TEST(Config, ShippedConfigsAreValid) {
  for (const char* name : {"kitti05.yaml", "stlucia.yaml", "newcollege.yaml", "sample.yaml"}) {
    EXPECT_NO_THROW(LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/" + name)) << name;
  }
}

}  // namespace
}  // namespace loopdetect
