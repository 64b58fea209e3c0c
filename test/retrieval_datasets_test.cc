// The retrieval benchmark readers on tiny folders in the published layouts
// (test/data/retrieval_layouts: names only, no image is decoded), the sequence place-recognition
// set against a trajectory worked out by hand, and the benchmark scores (Oxford's AP, recall@K)
// against hand-computed rankings.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "loopdetect/errors.h"
#include "loopdetect/retrieval_datasets.h"
#include "loopdetect/retrieval_metrics.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

std::string Layout(const std::string& relative) { return test::DataPath("retrieval_layouts/" + relative); }

// A copy of a layout folder that a test may damage.
std::string CopyLayout(const TempDir& dir, const std::string& layout) {
  const std::string target = dir.file(layout);
  std::filesystem::create_directories(std::filesystem::path(target).parent_path());
  std::filesystem::copy(Layout(layout), target, std::filesystem::copy_options::recursive);
  return target;
}

TEST(ReadUkbench, GroupsFourConsecutiveNumbersAndLetsEveryImageQuery) {
  const RetrievalDataset d = ReadUkbench(Layout("ukbench"));
  ASSERT_EQ(d.images.size(), 8u);  // README.txt is not an image of the benchmark
  EXPECT_EQ(d.names[5], "ukbench00005.jpg");
  ASSERT_EQ(d.queries.size(), 8u);
  EXPECT_EQ(d.queries[0].relevant, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(d.queries[0].junk, (std::vector<int>{0}));  // itself: neither right nor wrong
  EXPECT_EQ(d.queries[5].relevant, (std::vector<int>{4, 6, 7}));
  EXPECT_EQ(d.queries[5].database_size, 8);
  EXPECT_EQ(d.groups, (std::vector<int>{0, 0, 0, 0, 1, 1, 1, 1}));
}

TEST(ReadUkbench, NamesTheFileOfABadNameAndTheMissingFolder) {
  TempDir dir;
  const std::string root = CopyLayout(dir, "ukbench");
  WriteText(root + "/ukbench123.jpg", "");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadUkbench(root); }, {root + "/ukbench123.jpg", "ukbenchNNNNN.jpg"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { ReadUkbench(dir.file("none")); }, {dir.file("none"), "no such folder"}));
}

TEST(ReadHolidays, TheXx00ImageQueriesTheRestOfItsGroup) {
  const RetrievalDataset d = ReadHolidays(Layout("holidays"));
  ASSERT_EQ(d.images.size(), 6u);
  ASSERT_EQ(d.queries.size(), 3u);  // groups 1000, 1001, 1002
  EXPECT_EQ(d.queries[0].name, "100000.jpg");
  EXPECT_EQ(d.queries[0].relevant, (std::vector<int>{1}));
  EXPECT_EQ(d.queries[1].image, 2);
  EXPECT_EQ(d.queries[1].relevant, (std::vector<int>{3, 4}));
  EXPECT_EQ(d.queries[1].junk, (std::vector<int>{2}));
  EXPECT_TRUE(d.queries[2].relevant.empty());  // 100200.jpg alone in its group
  EXPECT_EQ(d.groups, (std::vector<int>{1000, 1000, 1001, 1001, 1001, 1002}));
}

TEST(ReadHolidays, NamesABadFileAndAGroupWithoutItsQuery) {
  TempDir dir;
  std::string root = CopyLayout(dir, "holidays");
  WriteText(root + "/1003.jpg", "");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadHolidays(root); }, {root + "/1003.jpg", "NNNNxx.jpg"}));
  std::filesystem::remove(root + "/1003.jpg");
  std::filesystem::remove(root + "/100100.jpg");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadHolidays(root); }, {"group 1001", "100100.jpg"}));
}

TEST(ReadOxford, ReadsTheQueryBoxAndGoodOkAsRelevantJunkApart) {
  const RetrievalDataset d = ReadOxford(Layout("oxford/images"), Layout("oxford/gt"));
  // Images in name order: all_souls_000013, _000026, _000051, ashmolean_000000, _000007,
  // christ_church_000179, magdalen_000078.
  ASSERT_EQ(d.images.size(), 7u);
  ASSERT_EQ(d.queries.size(), 2u);
  const RetrievalQuery& q = d.queries[0];
  EXPECT_EQ(q.name, "all_souls_1");
  EXPECT_EQ(q.image, 0);  // "oxc1_all_souls_000013": Oxford's prefix dropped
  ASSERT_TRUE(q.has_region);
  EXPECT_DOUBLE_EQ(q.region.x1, 136.5);
  EXPECT_DOUBLE_EQ(q.region.y1, 34.1);
  EXPECT_DOUBLE_EQ(q.region.x2, 648.5);
  EXPECT_DOUBLE_EQ(q.region.y2, 955.4);
  EXPECT_EQ(q.relevant, (std::vector<int>{0, 1, 2}));  // good 13, 26 + ok 51
  EXPECT_EQ(q.junk, (std::vector<int>{5}));
  EXPECT_EQ(q.database_size, 7);
  EXPECT_EQ(d.queries[1].name, "ashmolean_1");
  EXPECT_EQ(d.queries[1].image, 4);
  EXPECT_EQ(d.queries[1].relevant, (std::vector<int>{3}));  // an empty _ok.txt
  EXPECT_EQ(d.queries[1].junk, (std::vector<int>{6}));
}

TEST(ReadOxford, ReadsParisWithItsLandmarkFoldersAndDropsMissingJunk) {
  const RetrievalDataset d = ReadOxford(Layout("paris/images"), Layout("paris/gt"));
  // defense/000038, 000100, 000605, eiffel/000000, 000266
  ASSERT_EQ(d.images.size(), 5u);
  ASSERT_EQ(d.queries.size(), 1u);
  EXPECT_EQ(d.queries[0].image, 2);
  EXPECT_EQ(d.queries[0].relevant, (std::vector<int>{0, 2}));
  EXPECT_EQ(d.queries[0].junk, (std::vector<int>{1}));
  EXPECT_TRUE(test::HasWarning(d.warnings, {"defense_1_junk.txt", "1 junk images"}));
}

TEST(ReadOxford, NamesTheFileAndLineOfMalformedGroundTruth) {
  TempDir dir;
  const std::string images = Layout("oxford/images");
  std::string gt = CopyLayout(dir, "oxford/gt");
  WriteText(gt + "/all_souls_1_query.txt", "oxc1_all_souls_000013 136.5 34.1 648.5\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadOxford(images, gt); }, {gt + "/all_souls_1_query.txt:1", "x1 y1 x2 y2"}));
  WriteText(gt + "/all_souls_1_query.txt", "oxc1_all_souls_000013 136.5 34.1 six 955.4\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadOxford(images, gt); }, {gt + "/all_souls_1_query.txt:1", "x2"}));
  WriteText(gt + "/all_souls_1_query.txt", "oxc1_all_souls_000099 1 2 3 4\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadOxford(images, gt); }, {gt + "/all_souls_1_query.txt:1", "all_souls_000099"}));
  WriteText(gt + "/all_souls_1_query.txt", "oxc1_all_souls_000013 1 2 3 4\n");
  WriteText(gt + "/all_souls_1_good.txt", "all_souls_000013\nmissing_000001\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadOxford(images, gt); }, {gt + "/all_souls_1_good.txt:2", "missing_000001"}));
  WriteText(gt + "/all_souls_1_good.txt", "all_souls_000013\n");
  std::filesystem::remove(gt + "/all_souls_1_junk.txt");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { ReadOxford(images, gt); }, {gt + "/all_souls_1_junk.txt", "no such file"}));
  WriteText(gt + "/all_souls_1_junk.txt", "all_souls_000013\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadOxford(images, gt); }, {gt + "/all_souls_1_junk.txt:1", "junk and also good"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { ReadOxford(images, dir.file("empty_gt")); }, {dir.file("empty_gt")}));
}

TEST(ReadGroupsRetrieval, ReadsImagesInSubFoldersAndNamesAMissingOne) {
  const RetrievalDataset d = ReadGroupsRetrieval(Layout("groups"), Layout("groups/groups.tsv"));
  ASSERT_EQ(d.images.size(), 5u);
  EXPECT_EQ(d.names[2], "scene_b/0000.jpg");
  EXPECT_EQ(d.queries[0].relevant, (std::vector<int>{1}));
  EXPECT_EQ(d.queries[3].relevant, (std::vector<int>{2, 4}));
  EXPECT_EQ(d.queries[3].junk, (std::vector<int>{3}));
  TempDir dir;
  WriteText(dir.file("g.tsv"), "image\tgroup\nscene_a/0000.jpg\t0\nscene_c/0000.jpg\t1\n");
  EXPECT_TRUE(ThrowsWith<IoError>([&] { ReadGroupsRetrieval(Layout("groups"), dir.file("g.tsv")); },
                                  {"scene_c/0000.jpg: no such image (listed on " + dir.file("g.tsv") + ":3)"}));
  WriteText(dir.file("g.tsv"), "image\tgroup\nscene_a/0000.jpg\tzero\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadGroupsRetrieval(Layout("groups"), dir.file("g.tsv")); }, {dir.file("g.tsv") + ":2"}));
}

TEST(ParseRetrievalDatasetType, KnowsTheLayoutsAndListsThemOtherwise) {
  EXPECT_EQ(ParseRetrievalDatasetType("Paris"), RetrievalDatasetType::kOxford);
  EXPECT_EQ(ParseRetrievalDatasetType("kitti"), RetrievalDatasetType::kSequence);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { ParseRetrievalDatasetType("flickr"); }, {"flickr", "ukbench, holidays"}));
}

// Out and back along x, 5 m and 1 s per frame: frame k at x = 5k up to k = 10, then
// x = 100 - 5k back to 0 at k = 20. By hand (radius 4 m, 10 s, 25 m, dislocal 2 s): frames
// i and j are within 4 m only when i + j = 20 (the same spot), eligible when i - j >= 10 (the
// path between them is 5 (i - j) m), so the queries are i = 15 .. 20 with relevant {20 - i};
// the database of i is frames 0 .. i - 3 (older than 2 s), of which i - 9 .. i - 3 are not
// eligible (junk).
TEST(MakeSequenceRetrieval, QueriesAreTheLoopFramesAgainstTheFramesOlderThanTheWindow) {
  TempDir dir;
  const std::string seq = dir.file("kitti/sequences/00");
  std::filesystem::create_directories(seq + "/image_0");
  std::string poses, times;
  for (int k = 0; k <= 20; ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "/image_0/%06d.png", k);
    ASSERT_TRUE(cv::imwrite(seq + name, cv::Mat(8, 8, CV_8UC1, cv::Scalar(k))));
    const int x = k <= 10 ? 5 * k : 100 - 5 * k;
    poses += "1 0 0 " + std::to_string(x) + " 0 1 0 0 0 0 1 0\n";
    times += std::to_string(k) + ".0\n";
  }
  WriteText(dir.file("kitti/poses/00.txt"), poses);
  WriteText(seq + "/times.txt", times);
  DatasetOptions options;
  options.type = DatasetType::kKitti;
  options.root = dir.file("kitti");
  options.sequence = "00";
  const Dataset dataset = Dataset::Open(options);
  const GroundTruth gt = GroundTruth::FromPositions(dataset.frames(), GroundTruthOptions{});
  const RetrievalDataset d = MakeSequenceRetrieval(dataset, gt, SequenceRetrievalOptions{});
  ASSERT_EQ(d.images.size(), 21u);
  ASSERT_EQ(d.queries.size(), 6u);
  for (int n = 0; n < 6; ++n) {
    const int i = 15 + n;
    const RetrievalQuery& q = d.queries[static_cast<std::size_t>(n)];
    EXPECT_EQ(q.image, i);
    EXPECT_EQ(q.database_size, i - 2) << i;
    EXPECT_EQ(q.relevant, (std::vector<int>{20 - i})) << i;
    std::vector<int> junk;
    for (int j = i - 9; j <= i - 3; ++j) junk.push_back(j);
    EXPECT_EQ(q.junk, junk) << i;
  }
  SequenceRetrievalOptions bad;
  bad.dislocal_s = -1;
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { MakeSequenceRetrieval(dataset, gt, bad); }, {"dislocal_s"}));
}

// ---- scores -------------------------------------------------------------------------------

TEST(OxfordAveragePrecision, IsTheTrapezoidOfCompute_apAndDiffersFromMeanPrecision) {
  // Ranking [bad, junk, good, good], 2 relevant. Junk skipped: [bad, good, good].
  // compute_ap: rank 1 bad: recall 0, precision 0 -> +0; rank 2 good: recall 1/2, precision 1/2
  // -> +(1/2)(0 + 1/2)/2 = 1/8; rank 3 good: recall 1, precision 2/3 -> +(1/2)(1/2 + 2/3)/2 =
  // 7/24. AP = 1/8 + 7/24 = 5/12. Mean precision at the hits: (1/2 + 2/3) / 2 = 7/12.
  const std::vector<bool> judged = JudgeRanking({10, 11, 12, 13}, {12, 13}, {11});
  ASSERT_EQ(judged, (std::vector<bool>{false, true, true}));
  EXPECT_DOUBLE_EQ(OxfordAveragePrecision(judged, 2), 5.0 / 12.0);
  EXPECT_DOUBLE_EQ(AveragePrecision(judged, 2), 7.0 / 12.0);
  // A relevant image first: (1/2)(1 + 1)/2 = 1/2 for it, then bad (recall unchanged), then good
  // at rank 3: (1/2)(1/2 + 2/3)/2 = 7/24. AP = 19/24 (mean precision: (1 + 2/3)/2 = 5/6).
  EXPECT_DOUBLE_EQ(OxfordAveragePrecision({true, false, true}, 2), 19.0 / 24.0);
  // Perfect ranking: 1; a relevant image never ranked contributes 0: one of two found at rank 1
  // gives (1/2)(1 + 1)/2 = 1/2.
  EXPECT_DOUBLE_EQ(OxfordAveragePrecision({true, true, false}, 2), 1.0);
  EXPECT_DOUBLE_EQ(OxfordAveragePrecision({true, false}, 2), 0.5);
  EXPECT_DOUBLE_EQ(OxfordAveragePrecision({}, 0), 0.0);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { OxfordAveragePrecision({true, true}, 1); }, {"num_relevant 1"}));
}

TEST(BenchmarkApDefinition, IsTheTrapezoidForOxfordAndHolidays) {
  EXPECT_EQ(BenchmarkApDefinition(RetrievalDatasetType::kOxford), ApDefinition::kOxfordTrapezoid);
  EXPECT_EQ(BenchmarkApDefinition(RetrievalDatasetType::kHolidays), ApDefinition::kOxfordTrapezoid);
  EXPECT_EQ(BenchmarkApDefinition(RetrievalDatasetType::kGroups), ApDefinition::kMeanPrecisionAtHits);
  EXPECT_STREQ(ApDefinitionName(ApDefinition::kOxfordTrapezoid), "oxford_trapezoid");
}

TEST(ScoreBenchmark, RecallAtKTop1AndBothMapsOfHandMadeRankings) {
  // Three queries over a database of 6 images.
  std::vector<RetrievalQuery> queries(3);
  for (RetrievalQuery& q : queries) q.database_size = 6;
  queries[0].name = "a";  // relevant {2, 3}, junk {1}: the ranking of the test above
  queries[0].relevant = {2, 3};
  queries[0].junk = {1};
  queries[1].name = "b";  // relevant {5} found at (junk-free) rank 1
  queries[1].relevant = {5};
  queries[1].junk = {0};
  queries[2].name = "c";  // nothing to find: not scored
  const std::vector<std::vector<int>> rankings = {{0, 1, 2, 3, 4, 5}, {0, 5, 1}, {3}};
  const BenchmarkScores s = ScoreBenchmark(rankings, queries, 3);
  EXPECT_EQ(s.queries, 2);
  EXPECT_EQ(s.queries_without_relevant, 1);
  // a: first hit at junk-free rank 2 (0 bad, 1 junk, 2 good); b: rank 1.
  EXPECT_EQ(s.recall_at, (std::vector<double>{0.5, 1.0, 1.0}));
  EXPECT_DOUBLE_EQ(s.top1_percent, 50.0);
  EXPECT_DOUBLE_EQ(s.RecallAt(10), 1.0);  // beyond max_k: the last value
  EXPECT_DOUBLE_EQ(s.map_oxford, (5.0 / 12.0 + 1.0) / 2.0);
  EXPECT_DOUBLE_EQ(s.map_mean_precision, (7.0 / 12.0 + 1.0) / 2.0);
  // N-S: 1 + hits among the first 3 junk-free: a [bad, good, good] 3, b [good, bad] 2.
  EXPECT_DOUBLE_EQ(s.ns_score, (3.0 + 2.0) / 2.0);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreBenchmark({{0, 6}, {}, {}}, queries, 3); }, {"query a", "image 6"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreBenchmark({{0, 0}, {}, {}}, queries, 3); }, {"listed twice"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreBenchmark(rankings, queries, 0); }, {"max_k"}));
}

}  // namespace
}  // namespace loopdetect
