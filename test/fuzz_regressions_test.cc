// Regression tests for what the fuzz targets (test/fuzz/, tools/fuzz.sh) found, each with the
// input that failed inlined (minimised where the original was long). Several findings were
// undefined behaviour that only a sanitizer sees: these tests prove their fix under
// tools/sanitize.sh, which runs the whole suite with ASan + UBSan.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loopdetect/config.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/database.h"
#include "loopdetect/errors.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/fixture_util.h"
#include "test/fuzz/fuzz_fixtures.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::ThrowsWith;

// The vocabulary and detector options of fuzz_database / fuzz_checkpoint (test/fuzz/fuzz_fixtures.h).
std::shared_ptr<const Vocabulary> FuzzVocabulary() {
  return std::make_shared<const Vocabulary>(internal::MakeSyntheticVocabulary(3, 3, 7));
}

LoopDetectorOptions FuzzDetectorOptions() {
  LoopDetectorOptions o;
  o.direct_index_levels_up = 1;
  return o;
}

// fuzz_database, fuzz_checkpoint (their first seeds): a frame without features and a detector
// without a previous frame write empty arrays; reading one back passed a null pointer to memcpy
// (UBSan: "null pointer passed as argument 1"). Fixed in BinaryReader::GetVector.
TEST(FuzzRegressions, EmptyArraysInDatabaseAndCheckpointFilesLoad) {
  test::TempDir dir;
  const auto vocabulary = FuzzVocabulary();
  Database db(vocabulary, 1);
  db.Add(std::vector<Descriptor256>{});  // no features: no words, empty direct index
  db.Add(std::vector<Descriptor256>(3, vocabulary->node_descriptor(vocabulary->node_of_word(4))));
  db.Save(dir.file("db.lddb"));
  const Database back = Database::Load(dir.file("db.lddb"), vocabulary);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(back.bow(0).empty());
  EXPECT_EQ(back.bow(1), db.bow(1));

  LoopDetector fresh(vocabulary, FuzzDetectorOptions());
  fresh.Save(dir.file("empty.ldck"));
  EXPECT_EQ(LoopDetector::Load(dir.file("empty.ldck"), vocabulary, FuzzDetectorOptions()).num_frames(), 0u);
  LoopDetector one(vocabulary, FuzzDetectorOptions());
  one.Process(Features{}, 0.0);
  one.Save(dir.file("one.ldck"));
  EXPECT_EQ(LoopDetector::Load(dir.file("one.ldck"), vocabulary, FuzzDetectorOptions()).num_frames(), 1u);
}

// fuzz_vocabulary_dbow2: OpenCV's YAML parser throws std::length_error (not cv::Exception) for a
// key that is only ':' (minimised from a 1368-byte mutation of a valid file); it escaped as an
// untyped exception. Now a FormatError naming the file.
// The checkpoint seeds of fuzz_checkpoint must be of the current format, or the fuzzer stops at
// the version check (they were format 5 until session 11, two formats behind): each loads into
// the index it was written by, with its six frames.
TEST(FuzzRegressions, TheCheckpointSeedsAreOfTheCurrentFormat) {
  const std::string dir = std::string(LOOPDETECT_SOURCE_DIR) + "/test/fuzz/corpus/fuzz_checkpoint/";
  const std::vector<std::string> seeds = {"six_frames.ldck", "six_frames_hashbow.ldck", "six_frames_hbst.ldck"};
  for (int which = 0; which < fuzz::kFuzzIndexes; ++which) {
    const LoopDetector detector =
        LoopDetector::Load(dir + seeds[static_cast<std::size_t>(which)], fuzz::FuzzIndex(which), fuzz::FuzzDetectorOptions(), {},
                           fuzz::FuzzIntrinsics());
    EXPECT_EQ(detector.num_frames(), 6u) << seeds[static_cast<std::size_t>(which)];
  }
  EXPECT_EQ(LoopDetector::Load(dir + "empty.ldck", fuzz::FuzzIndex(0), fuzz::FuzzDetectorOptions(), {}, fuzz::FuzzIntrinsics())
                .num_frames(),
            0u);
}

TEST(FuzzRegressions, OpenCvStandardExceptionsBecomeFormatErrors) {
  test::TempDir dir;
  const std::string path = dir.file("voc.yml");
  test::WriteText(path, "%YAML:1.0\nvocabulary:\n   k: 2\n   :");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { Vocabulary::Load(path); }, {path, "DBoW2"}));
}

// fuzz_vocabulary_dbow2 (timeout): OpenCV 4.6's YAML parser never returns when text follows the
// first top-level collection and a line goes on with '-' (minimised from a 443-byte input). The
// importer refuses text that is not one mapping at column 0 before OpenCV parses it.
TEST(FuzzRegressions, YamlThatHangsOpenCvIsRefusedAtOnce) {
  test::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"%YAML:1.0\n - 1\nx  -\n ", "expected a mapping at column 0"},
      {"%YAML:1.\n -{r:\"\"}\n$  -\n ", "expected a mapping at column 0"},
      {"%YAML:1.0\nvocabulary:\n   k: 2\n...\n-\n", "a second YAML document"},
      {"%YAML:1.0\nvocabulary:\n   k: 2\n---\n-\n", "a second YAML document"},
      {"%YAML:1.0\n---\n", "no content"},
      {std::string("%YAML:1.0\nvocabulary:\0\n", 23), "NUL byte"},
  };
  for (const auto& [text, message] : cases) {
    const std::string path = dir.file("voc.yml");
    test::WriteText(path, text);
    EXPECT_TRUE(ThrowsWith<FormatError>([&] { Vocabulary::Load(path); }, {path, message})) << text;
  }
  // What DBoW2 and OpenCV write still loads (header, '---', comments).
  const Vocabulary v = internal::MakeSyntheticVocabulary(2, 2, 3);
  v.Save(dir.file("ok.yml"));
  std::string text = test::ReadText(dir.file("ok.yml"));
  ASSERT_EQ(text.rfind("%YAML:1.0\n---\n", 0), 0u) << text.substr(0, 40);
  test::WriteText(dir.file("commented.yml"), "%YAML:1.0\n# a comment\n\n---\n" + text.substr(14));
  EXPECT_EQ(Vocabulary::Load(dir.file("commented.yml")), v);
}

// fuzz_config (round trip): `--set dataset.root=8x y` is relative to the working directory, but
// the config.yaml a run writes was read back relative to its own folder, so the written file
// named another dataset. Relative paths are now written absolute.
TEST(FuzzRegressions, WrittenConfigReadsBackToTheSameConfig) {
  test::TempDir dir;
  const RunConfig config = MakeRunConfig({"detector.alpha=0.5", "run.pipelined=off", "vocabulary.seed=3", "dataset.root=8x y",
                                          "dataset.poses_file=poses/00.txt", "vocabulary.file=../v.ldv"});
  const std::string yaml = ConfigToYaml(config);
  test::WriteText(dir.file("sub/config.yaml"), yaml);
  const RunConfig back = LoadRunConfig(dir.file("sub/config.yaml"));
  EXPECT_EQ(ConfigToYaml(back), yaml);
  EXPECT_EQ(back.dataset.root, (std::filesystem::current_path() / "8x y").string());
  EXPECT_EQ(back.vocabulary.file, std::filesystem::current_path().parent_path().string() + "/v.ldv");
}

// fuzz_config: a mapping key that is not a scalar ("? [a, b]: 1", or the 47-byte input below)
// threw YAML::TypedBadConversion out of LoadRunConfig. Now one more configuration problem.
TEST(FuzzRegressions, NonScalarConfigKeysAreConfigErrors) {
  test::TempDir dir;
  const std::string path = dir.file("config.yaml");
  test::WriteText(path, "dataset:\n  type: folder\n?  ro?t: \"images dmn: \n");
  EXPECT_TRUE(ThrowsWith<ConfigError>([&] { LoadRunConfig(path); }, {path, "line 3", "is not a plain name"}));
  test::WriteText(path, "detector:\n  alpha: 2\n? [a, b]\n: 1\n");
  EXPECT_TRUE(ThrowsWith<ConfigError>([&] { LoadRunConfig(path); }, {"line 3: a key is not a plain name"}));
}

}  // namespace
}  // namespace loopdetect
