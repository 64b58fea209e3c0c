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
  EXPECT_EQ(c.pipeline_frames, 256);                // default kept
  EXPECT_EQ(c.extraction_threads, 2);
  EXPECT_EQ(LoadRunConfig(path, {"run.pipeline_frames=7"}).pipeline_frames, 7);
}

TEST(Config, EveryUnknownKeyWrongTypeAndOutOfRangeValueIsListedAtOnce) {
  test::TempDir dir;
  const std::string path = Write(dir, "detector:\n  alpha: lots\n  k: -1\n  bogus: 3\nfeatures:\n  num_features: 0\n");
  try {
    LoadRunConfig(path, {"verification.ratio=2", "nope.key=1", "run.pipeline_frames=0"});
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
    EXPECT_NE(what.find("--set run.pipeline_frames: pipeline_frames must be in 1..100000, got 0"), std::string::npos) << what;
    EXPECT_GE(e.problems().size(), 7u);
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

TEST(Config, OdometryKeysParseAndAppearInTheDump) {
  test::TempDir dir;
  const std::string path = Write(dir, "dataset:\n  root: /data\n  odometry_file: vo/odometry.txt\n  odometry_format: tum\n"
                                      "odometry:\n  seed: 9\n  scale_error: 0.02\n  heading_drift_deg_per_m: 0.004\n"
                                      "  heading_noise_deg_per_sqrt_m: 0.01\n  translation_noise_m_per_sqrt_m: 0.03\n");
  const RunConfig c = LoadRunConfig(path);
  EXPECT_EQ(c.dataset.odometry_file, dir.path() + "/vo/odometry.txt");  // relative to the config's folder
  EXPECT_EQ(c.dataset.odometry_format, PoseFormat::kTum);
  EXPECT_FALSE(c.dataset.simulate_odometry);
  EXPECT_EQ(c.dataset.odometry_simulation.seed, 9u);
  EXPECT_DOUBLE_EQ(c.dataset.odometry_simulation.scale_error, 0.02);
  EXPECT_DOUBLE_EQ(c.dataset.odometry_simulation.heading_drift_deg_per_m, 0.004);
  EXPECT_DOUBLE_EQ(c.dataset.odometry_simulation.heading_noise_deg_per_sqrt_m, 0.01);
  EXPECT_DOUBLE_EQ(c.dataset.odometry_simulation.translation_noise_m_per_sqrt_m, 0.03);
  const RunConfig simulated = MakeRunConfig({"dataset.root=/data", "odometry.simulate=true"});
  EXPECT_TRUE(simulated.dataset.simulate_odometry);
  EXPECT_TRUE(simulated.dataset.odometry_file.empty());
  // Defaults in the dump, in their own section.
  const std::string yaml = ConfigToYaml(RunConfig{});
  EXPECT_NE(yaml.find("  odometry_file: \"\"\n  odometry_format: kitti\nodometry:\n  simulate: false\n  seed: 0\n"
                      "  scale_error: 0.01\n"),
            std::string::npos)
      << yaml;
  const RunConfig back = LoadRunConfig(Write(dir, ConfigToYaml(c)));
  for (const std::string& key : ConfigKeys()) EXPECT_EQ(GetConfigValue(back, key), GetConfigValue(c, key)) << key;
}

TEST(Config, OdometryFileAndSimulationTogetherAndBadOdometryValuesAreErrors) {
  test::TempDir dir;
  const std::string path = Write(dir, "dataset:\n  root: /data\n  odometry_file: /vo.txt\n  odometry_format: csv\n"
                                      "odometry:\n  simulate: true\n  scale_error: -0.1\n  heading_drift_deg_per_m: x\n");
  try {
    LoadRunConfig(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("dataset: odometry_file and simulate_odometry (odometry.simulate) both give"), std::string::npos) << what;
    EXPECT_NE(what.find("dataset: odometry_format must be kitti or tum"), std::string::npos) << what;
    EXPECT_NE(what.find("odometry: scale_error must be >= 0"), std::string::npos) << what;
    EXPECT_NE(what.find("line 8: odometry.heading_drift_deg_per_m: expected a finite number"), std::string::npos) << what;
    EXPECT_EQ(e.problems().size(), 4u) << what;
  }
}

TEST(Config, ShippedConfigsAreValid) {
  for (const char* name : {"kitti05.yaml", "stlucia.yaml", "newcollege.yaml", "sample.yaml"}) {
    EXPECT_NO_THROW(LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/" + name)) << name;
  }
}

TEST(ConfigDetector, VocabularyOfTheConfigIsLoadedCheckedOrNotNeeded) {
  RunConfig c = LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml");
  // sample.yaml: the demo's k=10 L=5 vocabulary.
  const auto vocabulary = LoadConfigVocabulary(c);
  ASSERT_NE(vocabulary, nullptr);
  EXPECT_EQ(vocabulary->branching(), 10);
  EXPECT_EQ(vocabulary->levels(), 5);
  LoopDetector detector = MakeConfigDetector(c, vocabulary, std::nullopt);
  EXPECT_EQ(detector.num_frames(), 0u);
  EXPECT_EQ(detector.options().verification.min_inliers, 50);
  EXPECT_EQ(detector.index().method(), IndexMethod::kVocabularyTree);

  // L=5 has levels 0..4 above the leaves.
  c.detector.direct_index_levels_up = 5;
  try {
    LoadConfigVocabulary(c);
    ADD_FAILURE() << "direct_index_levels_up 5 accepted on L=5";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("vocabulary.ldv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("must be 0..4"), std::string::npos) << e.what();
  }
  c.detector.direct_index_levels_up = 2;
  c.vocabulary.file.clear();
  EXPECT_THROW(LoadConfigVocabulary(c), InvalidArgumentError);  // the tree needs one
  c.index.method = IndexMethod::kHashBow;
  EXPECT_EQ(LoadConfigVocabulary(c), nullptr);
  EXPECT_EQ(MakeConfigIndex(c, nullptr)->method(), IndexMethod::kHashBow);
}

}  // namespace
}  // namespace loopdetect

namespace loopdetect {
namespace {

// features.type / features.model (issue 13): parsed and kept; the detector takes orb only, so a
// run configuration with another type is refused with the reason; an unknown type names the valid ones.
TEST(Config, FeaturesTypeIsParsedAndOtherTypesNeedTheVocabularyTree) {
  const RunConfig orb = MakeRunConfig({"dataset.root=somewhere", "features.type=ORB", "features.model=net.onnx"});
  EXPECT_EQ(orb.feature_type, "orb");
  EXPECT_EQ(GetConfigValue(orb, "features.model"), "net.onnx");
  EXPECT_EQ(MakeRunConfig({"dataset.root=somewhere", "features.type=sift"}).feature_type, "sift");
  try {
    MakeRunConfig({"dataset.root=somewhere", "features.type=brisk", "index.method=hashbow"});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("index.method: hashbow indexes 256-bit ORB descriptors; features.type brisk needs vocabulary_tree"), std::string::npos) << m;
  }
  try {
    MakeRunConfig({"dataset.root=somewhere", "features.type=onnx"});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("features.model: features.type onnx needs the model file"), std::string::npos) << e.what();
  }
  try {
    MakeRunConfig({"dataset.root=somewhere", "features.type=surf"});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("orb, brisk, akaze, sift, onnx"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace loopdetect
