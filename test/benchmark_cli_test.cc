// `loopdetect benchmark` as a user runs it: the grid of a YAML file on the shipped UKBench
// samples, with a features type that is not implemented and float features on the 256-bit
// indexes (unsupported rows) and a dataset that cannot be read (error rows) while the other
// cells complete.
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/cli_util.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::TempDir;
using test::WriteText;

// Rows of a CSV text, fields unquoted ("" inside quotes is a quote).
std::vector<std::vector<std::string>> ParseCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      rows.back().push_back(field);
      field.clear();
    } else if (c == '\n') {
      rows.back().push_back(field);
      field.clear();
      rows.emplace_back();
    } else {
      field += c;
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

using Row = std::map<std::string, std::string>;

std::vector<Row> ReadRows(const std::string& path) {
  const auto table = ParseCsv(test::ReadText(path));
  std::vector<Row> rows;
  for (std::size_t r = 1; r < table.size(); ++r) {
    Row row;
    for (std::size_t c = 0; c < table[0].size() && c < table[r].size(); ++c) row[table[0][c]] = table[r][c];
    rows.push_back(row);
  }
  return rows;
}

TEST(BenchmarkCli, RunsTheGridWithUnsupportedAndErrorRowsWhileTheOtherCellsComplete) {
  TempDir dir;
  WriteText(dir.file("bench.yaml"),
            "datasets:\n"
            "  - {name: broken, type: oxford, images: " + dir.file("no_images") + ", gt: " + dir.file("no_gt") + "}\n"
            "  - {name: ukbench56, type: groups, images: " + test::DataPath("ukbench56") + ", groups: " +
                test::DataPath("ukbench56/groups.tsv") + "}\n"
            "  - {name: ukbench8, type: ukbench, images: " + test::DataPath("ukbench") + ", vocabulary: {k: 8, levels: 3, seed: 1}}\n"
            "methods: [vocabulary_tree, hashbow, hbst]\n"
            "features:\n"
            "  - {type: orb, num_features: 1000}\n"
            "  - {type: sift, num_features: 500}\n"
            "  - {type: surf}\n");
  const test::CliOutcome o = test::RunCli("benchmark --config " + dir.file("bench.yaml") + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::string header = test::ReadText(dir.file("out/benchmark.csv")).substr(0, 300);
  for (const char* column : {"method", "features", "dataset", "top1", "recall_at_1", "recall_at_5", "recall_at_10", "map", "add_ms",
                             "query_ms", "extract_ms_per_image", "status", "error"}) {
    EXPECT_NE(header.find(std::string(column) + ","), std::string::npos) << column << " in " << header;
  }
  const std::vector<Row> rows = ReadRows(dir.file("out/benchmark.csv"));
  ASSERT_EQ(rows.size(), 3u * 3u * 3u);  // datasets x features x methods
  int ok = 0;
  for (const Row& r : rows) {
    if (r.at("dataset") == "broken") {
      EXPECT_EQ(r.at("status"), "error") << r.at("method") << " " << r.at("features");
      EXPECT_NE(r.at("error").find(dir.file("no_images")), std::string::npos) << r.at("error");
    } else if (r.at("features") == "surf") {
      EXPECT_EQ(r.at("status"), "unsupported");
      EXPECT_NE(r.at("error").find("'surf' is not implemented"), std::string::npos) << r.at("error");
      EXPECT_EQ(r.at("top1"), "");
    } else if (r.at("features") == "sift" && r.at("method") != "vocabulary_tree") {
      EXPECT_EQ(r.at("status"), "unsupported");
      EXPECT_NE(r.at("error").find("HBST/HashBoW on float descriptors"), std::string::npos) << r.at("error");
      EXPECT_NE(r.at("error").find("sift (128 float)"), std::string::npos) << r.at("error");
      EXPECT_EQ(r.at("top1"), "");
    } else if (r.at("features") == "sift") {
      ++ok;
      EXPECT_EQ(r.at("status"), "ok") << r.at("error");
      EXPECT_GT(std::stod(r.at("map")), 0.0);
      EXPECT_NE(r.at("vocabulary").find("sift (128 float)"), std::string::npos) << r.at("vocabulary");
      if (r.at("dataset") == "ukbench56") {
        EXPECT_GE(std::stod(r.at("recall_at_1")), 0.90);  // 1.000 on the full-size copies (README)
      }
    } else {
      ++ok;
      EXPECT_EQ(r.at("status"), "ok") << r.at("error");
      EXPECT_EQ(r.at("error"), "");
      const double top1 = std::stod(r.at("top1")), r1 = std::stod(r.at("recall_at_1")), r5 = std::stod(r.at("recall_at_5")),
                   r10 = std::stod(r.at("recall_at_10")), map = std::stod(r.at("map"));
      EXPECT_NEAR(top1, 100.0 * r1, 0.01);  // the same number in %
      EXPECT_LE(r1, r5);
      EXPECT_LE(r5, r10);
      EXPECT_GT(map, 0.0);
      EXPECT_LE(map, 1.0);
      EXPECT_EQ(r.at("map_definition"), "mean_precision_at_hits");
      EXPECT_GT(std::stod(r.at("query_ms")), 0.0);
      EXPECT_GT(std::stod(r.at("extract_ms_per_image")), 0.0);
      EXPECT_EQ(r.at("queries"), r.at("dataset") == "ukbench56" ? "56" : "8");
      if (r.at("dataset") == "ukbench56" && r.at("method") == "vocabulary_tree") {
        // `loopdetect retrieval` on the same images and vocabulary settings: top-1 0.982, mAP 0.933
        // (README); the floors are those of its CLI test.
        EXPECT_GE(r1, 0.90);
        EXPECT_GE(map, 0.85);
        EXPECT_NE(r.at("vocabulary").find("trained on the dataset (k=10, L=4, seed 0)"), std::string::npos);
      }
      if (r.at("dataset") == "ukbench8" && r.at("method") == "vocabulary_tree") {
        EXPECT_NE(r.at("vocabulary").find("k=8, L=3, seed 1"), std::string::npos) << r.at("vocabulary");
      }
    }
  }
  EXPECT_EQ(ok, 2 * 3 + 2);  // orb x 3 methods, sift x vocabulary_tree, on the 2 datasets that read
  for (const char* file : {"benchmark.md", "recall_at_k.csv", "recall_at_k.png", "time_vs_accuracy.png"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(dir.file(std::string("out/") + file))) << file;
  }
  const std::string md = test::ReadText(dir.file("out/benchmark.md"));
  EXPECT_NE(md.find("## ukbench56"), std::string::npos);
  EXPECT_NE(md.find("| hbst | sift | ukbench8 | unsupported |"), std::string::npos) << md;
  // recall@K: 25 values per cell that ran.
  EXPECT_EQ(test::CountLines(test::ReadText(dir.file("out/recall_at_k.csv"))), 1u + 8u * 25u);
}

// The 8 UKBench images (2 objects x 4 views) laid out as INRIA Holidays and as Oxford 5k, with a
// query region: both layouts run end to end and are scored with the trapezoid AP.
TEST(BenchmarkCli, RunsTheHolidaysAndOxfordLayoutsWithQueryRegions) {
  TempDir dir;
  namespace fs = std::filesystem;
  for (int i = 0; i < 8; ++i) {
    char source[64], holidays[64], oxford[64];
    std::snprintf(source, sizeof(source), "ukbench/ukbench%05d.jpg", i);
    std::snprintf(holidays, sizeof(holidays), "holidays/1%03d%02d.jpg", i / 4, i % 4);
    std::snprintf(oxford, sizeof(oxford), "oxford/images/%s_%06d.jpg", i < 4 ? "a" : "b", i % 4);
    for (const char* target : {holidays, oxford}) {
      fs::create_directories(fs::path(dir.file(target)).parent_path());
      fs::copy_file(test::DataPath(source), dir.file(target));
    }
  }
  // Query a_1: the whole of a_000000 (640x480; the box overhangs by half a pixel, as Oxford's
  // real-valued boxes may); query b_1: the left half of b_000001.
  WriteText(dir.file("oxford/gt/a_1_query.txt"), "oxc1_a_000000 0 0 640.5 480\n");
  WriteText(dir.file("oxford/gt/a_1_good.txt"), "a_000000\na_000001\n");
  WriteText(dir.file("oxford/gt/a_1_ok.txt"), "a_000002\n");
  WriteText(dir.file("oxford/gt/a_1_junk.txt"), "a_000003\n");
  WriteText(dir.file("oxford/gt/b_1_query.txt"), "oxc1_b_000001 0 0 320 480\n");
  WriteText(dir.file("oxford/gt/b_1_good.txt"), "b_000000\nb_000001\nb_000002\nb_000003\n");
  WriteText(dir.file("oxford/gt/b_1_ok.txt"), "");
  WriteText(dir.file("oxford/gt/b_1_junk.txt"), "");
  WriteText(dir.file("bench.yaml"),
            "datasets:\n"
            "  - {name: holidays8, type: holidays, images: holidays}\n"
            "  - {name: oxford8, type: oxford, images: oxford/images, gt: oxford/gt}\n"
            "methods: [hashbow, hbst]\n"
            "features: [{type: orb, num_features: 500}]\n");
  const test::CliOutcome o = test::RunCli("benchmark --config " + dir.file("bench.yaml") + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::vector<Row> rows = ReadRows(dir.file("out/benchmark.csv"));
  ASSERT_EQ(rows.size(), 4u);
  for (const Row& r : rows) {
    ASSERT_EQ(r.at("status"), "ok") << r.at("error");
    EXPECT_EQ(r.at("queries"), "2");
    EXPECT_EQ(r.at("map_definition"), "oxford_trapezoid");
    EXPECT_EQ(r.at("map"), r.at("map_oxford"));
    if (r.at("dataset") == "oxford8") {
      // a_1's region is its whole image, which is in the database and relevant: the index returns
      // it first (score 1), so at least that query is right at rank 1.
      EXPECT_GE(std::stod(r.at("recall_at_1")), 0.5) << r.at("method");
    }
  }
}

TEST(BenchmarkCli, ABadConfigurationListsEveryProblemWithItsLine) {
  TempDir dir;
  WriteText(dir.file("bench.yaml"),
            "datasets:\n"
            "  - {name: a, type: groups, images: x, groupz: y}\n"
            "methods: [vocabulary_tree, bow_tree]\n"
            "features: [orb]\n");
  const test::CliOutcome o = test::RunCli("benchmark --config " + dir.file("bench.yaml") + " --out " + dir.file("out"));
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("line 2: datasets[0].groupz: unknown key"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("line 3: methods[1]"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("bow_tree"), std::string::npos) << o.output;
  EXPECT_EQ(test::RunCli("benchmark --config " + dir.file("bench.yaml")).exit_code, 2);  // no --out
  // An index key of a method: refused with the file, before any work.
  WriteText(dir.file("bench.yaml"),
            "datasets: [{name: a, type: ukbench, images: " + test::DataPath("ukbench") + "}]\n"
            "methods: [{name: h, method: hashbow, set: [index.hashbow.bitz=12]}]\n"
            "features: [orb]\n");
  const test::CliOutcome key = test::RunCli("benchmark --config " + dir.file("bench.yaml") + " --out " + dir.file("out"));
  EXPECT_EQ(key.exit_code, 1) << key.output;
  EXPECT_NE(key.output.find("index.hashbow.bitz"), std::string::npos) << key.output;
  EXPECT_EQ(key.output.find("dataset a ("), std::string::npos) << key.output;  // no dataset started
  const test::CliOutcome missing = test::RunCli("benchmark --config " + dir.file("none.yaml") + " --out " + dir.file("out"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find(dir.file("none.yaml")), std::string::npos) << missing.output;
}

TEST(BenchmarkCli, TheBallTreeRanksAsTheInvertedIndexDoesUnderL2ScoringAndMiniBatchTrains) {
  // With the vocabulary's scoring l2 the inverted index ranks the frames sharing a word by the
  // same score the ball tree computes over every frame, and both put the others after them in
  // id order: the two methods' rankings, so their scores, are the same. Under l1 they need not be.
  TempDir dir;
  WriteText(dir.file("bench.yaml"),
            "datasets:\n"
            "  - {name: l2, type: groups, images: " + test::DataPath("ukbench56") + ", groups: " + test::DataPath("ukbench56") +
                "/groups.tsv, vocabulary: {k: 8, levels: 3, scoring: l2}}\n"
            "  - {name: mb, type: groups, images: " + test::DataPath("ukbench56") + ", groups: " + test::DataPath("ukbench56") +
                "/groups.tsv, vocabulary: {k: 64, levels: 1, mini_batch: 256, mini_batch_iterations: 20}}\n"
            "methods: [vocabulary_tree, ball_tree]\n"
            "features:\n"
            "  - {type: orb, num_features: 300}\n"
            "  - {type: sift, num_features: 200}\n");
  const test::CliOutcome o = test::RunCli("benchmark --config " + dir.file("bench.yaml") + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::vector<Row> rows = ReadRows(dir.file("out/benchmark.csv"));
  ASSERT_EQ(rows.size(), 8u);
  std::map<std::string, Row> by;
  for (const Row& r : rows) {
    EXPECT_EQ(r.at("status"), "ok") << r.at("dataset") << " " << r.at("features") << " " << r.at("method") << ": " << r.at("error");
    by[r.at("dataset") + "/" + r.at("features") + "/" + r.at("method")] = r;
  }
  for (const char* f : {"orb", "sift"}) {
    const Row& tree = by.at(std::string("l2/") + f + "/vocabulary_tree");
    const Row& ball = by.at(std::string("l2/") + f + "/ball_tree");
    EXPECT_EQ(ball.at("index"), "ball tree over the bags (L2)");
    for (const char* column : {"top1", "recall_at_1", "recall_at_5", "recall_at_10", "map", "ns_score"})
      EXPECT_EQ(ball.at(column), tree.at(column)) << f << " " << column;
    EXPECT_NE(tree.at("vocabulary").find("l2"), std::string::npos) << tree.at("vocabulary");
  }
  EXPECT_NE(by.at("mb/sift/vocabulary_tree").at("vocabulary").find("mini-batch 256 x 20"), std::string::npos)
      << by.at("mb/sift/vocabulary_tree").at("vocabulary");
  EXPECT_GT(std::stod(by.at("mb/sift/vocabulary_tree").at("top1")), 50.0);  // 14 objects: chance is 5 %

  // ball_tree takes no index keys; a bad scoring or mini_batch is the file's error.
  WriteText(dir.file("bad.yaml"),
            "datasets: [{name: a, type: ukbench, images: " + test::DataPath("ukbench") +
                ", vocabulary: {scoring: l3, mini_batch: -2}}]\n"
            "methods: [{name: b, method: ball_tree, set: [index.hbst.max_leaf_size=10]}]\n"
            "features: [orb]\n");
  const test::CliOutcome bad = test::RunCli("benchmark --config " + dir.file("bad.yaml") + " --out " + dir.file("out2"));
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("vocabulary.scoring"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("vocabulary.mini_batch: must be >= 0"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("ball_tree takes no set:"), std::string::npos) << bad.output;
}

TEST(BenchmarkCli, AVocabularyOfAnotherKindTrainedByVocabTrainIsUsedByItsKindAndRefusedByOthers) {
  TempDir dir;
  const std::string images = test::DataPath("ukbench56");
  const test::CliOutcome train =
      test::RunCli("vocab train --type sift --images " + images + " --k 4 -L 2 --features 100 --out " + dir.file("sift.ldkv"));
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_EQ(test::ReadText(dir.file("sift.ldkv")).substr(0, 4), "LDKV");
  const test::CliOutcome info = test::RunCli("vocab info " + dir.file("sift.ldkv"));
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("descriptor: sift (128 float)"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("words: 16"), std::string::npos) << info.output;  // 4 x 4 leaves: 5600 rows are enough
  // An ORB file name for it, and an unknown type: refused.
  EXPECT_EQ(test::RunCli("vocab train --type sift --images " + images + " --out " + dir.file("x.ldv")).exit_code, 2);
  EXPECT_EQ(test::RunCli("vocab train --type surf --images " + images + " --out " + dir.file("x.ldkv")).exit_code, 2);

  WriteText(dir.file("bench.yaml"),
            "datasets:\n"
            "  - {name: u, type: groups, images: " + images + ", groups: " + images + "/groups.tsv, vocabulary: {file: " +
                dir.file("sift.ldkv") + "}}\n"
            "methods: [vocabulary_tree]\n"
            "features: [{type: sift, num_features: 100}, {type: brisk, num_features: 100}]\n");
  const test::CliOutcome o = test::RunCli("benchmark --config " + dir.file("bench.yaml") + " --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::vector<Row> rows = ReadRows(dir.file("out/benchmark.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("status"), "ok") << rows[0].at("error");
  EXPECT_NE(rows[0].at("vocabulary").find("sift.ldkv"), std::string::npos) << rows[0].at("vocabulary");
  EXPECT_EQ(rows[1].at("status"), "error");
  EXPECT_NE(rows[1].at("error").find("the vocabulary is for sift (128 float) descriptors, got brisk (512-bit binary)"), std::string::npos)
      << rows[1].at("error");
}

TEST(BenchmarkCli, TheShippedDemoConfigurationRunsOnTheRepositorysData) {
  TempDir dir;
  const test::CliOutcome o =
      test::RunCli("benchmark --config " + std::string(LOOPDETECT_SOURCE_DIR) + "/config/benchmark_demo.yaml --out " + dir.file("out"));
  ASSERT_EQ(o.exit_code, 0) << o.output;
  const std::vector<Row> rows = ReadRows(dir.file("out/benchmark.csv"));
  ASSERT_EQ(rows.size(), 9u);
  for (const Row& r : rows) EXPECT_EQ(r.at("status"), "ok") << r.at("dataset") << " " << r.at("method") << ": " << r.at("error");
}

}  // namespace
}  // namespace loopdetect
