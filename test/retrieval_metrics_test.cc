// Retrieval scores against values worked out by hand, and the groups file reader.
#include <gtest/gtest.h>

#include "loopdetect/errors.h"
#include "loopdetect/image_groups.h"
#include "loopdetect/retrieval_metrics.h"
#include "test/fixture_util.h"

namespace loopdetect {
namespace {

using test::TempDir;
using test::ThrowsWith;
using test::WriteText;

TEST(AveragePrecision, AveragesThePrecisionAtEachRelevantRank) {
  // Relevant at ranks 1 and 3 of 3 to find: (1/1 + 2/3) / 3.
  EXPECT_DOUBLE_EQ(AveragePrecision({true, false, true, false, false}, 3), (1.0 + 2.0 / 3.0) / 3.0);
  // Same ranking, only those 2 to find.
  EXPECT_DOUBLE_EQ(AveragePrecision({true, false, true, false, false}, 2), (1.0 + 2.0 / 3.0) / 2.0);
  // Last three of six: (1/4 + 2/5 + 3/6) / 3.
  EXPECT_DOUBLE_EQ(AveragePrecision({false, false, false, true, true, true}, 3), (0.25 + 0.4 + 0.5) / 3.0);
}

TEST(AveragePrecision, IsOneWhenTheRelevantImagesComeFirstAndZeroWhenNoneIsListed) {
  EXPECT_DOUBLE_EQ(AveragePrecision({true, true, true, false}, 3), 1.0);
  EXPECT_DOUBLE_EQ(AveragePrecision({false, false}, 3), 0.0);
  EXPECT_DOUBLE_EQ(AveragePrecision({}, 0), 0.0);
}

TEST(AveragePrecision, RefusesFewerRelevantImagesThanTheRankingHolds) {
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { AveragePrecision({true, true}, 1); }, {"num_relevant 1", "2 relevant"}));
}

TEST(TopK, TellsWhetherARelevantImageIsAmongTheFirstK) {
  const std::vector<bool> third = {false, false, true, false};
  EXPECT_FALSE(TopK(third, 1));
  EXPECT_FALSE(TopK(third, 2));
  EXPECT_TRUE(TopK(third, 3));
  EXPECT_TRUE(TopK(third, 10));  // k beyond the ranking
  EXPECT_FALSE(TopK({}, 5));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { TopK(third, 0); }, {"k must be >= 1"}));
}

TEST(NsScore, CountsTheQueryAsRankOneAndItsGroupAmongTheNextThree) {
  EXPECT_EQ(NsScore({true, true, true, false}), 4);
  EXPECT_EQ(NsScore({true, false, true, true}), 3);  // the 4th other image is rank 5 with the query
  EXPECT_EQ(NsScore({false, false, false, true}), 1);
  EXPECT_EQ(NsScore({}), 1);
  EXPECT_EQ(NsScore({true, true}, 2), 2);
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([] { NsScore({true}, 0); }, {"top must be >= 1"}));
}

// Six images in groups {0, 1, 2}, {3, 4}, {5}. Per query (ranking -> relevant):
//   q0: 1 3 2 4 5 -> 1 0 1 0 0  top1 yes  AP (1 + 2/3)/2      NS 3
//   q1: 3 4 0 2 5 -> 0 0 1 1 0  top1 no   AP (1/3 + 2/4)/2    NS 2
//   q2: 5 4 3     -> 0 0 0      top5 no   AP 0 (both missing) NS 1
//   q3: 4 0 1 2 5 -> 1 0 0 0 0  top1 yes  AP 1                NS 2
//   q4: 0 1 2 5 3 -> 0 0 0 0 1  top5 yes  AP 1/5              NS 1
//   q5: its group has no other image: not scored.
TEST(ScoreRankings, AveragesEachScoreOverTheQueriesThatHaveSomethingToFind) {
  const std::vector<int> groups = {0, 0, 0, 1, 1, 2};
  const std::vector<std::vector<int>> rankings = {
      {1, 3, 2, 4, 5}, {3, 4, 0, 2, 5}, {5, 4, 3}, {4, 0, 1, 2, 5}, {0, 1, 2, 5, 3}, {0, 1, 2, 3, 4}};
  const RetrievalScores s = ScoreRankings(rankings, groups);
  EXPECT_EQ(s.queries, 5);
  EXPECT_EQ(s.queries_without_relevant, 1);
  EXPECT_DOUBLE_EQ(s.top1_accuracy, 2.0 / 5.0);
  EXPECT_DOUBLE_EQ(s.top5_accuracy, 4.0 / 5.0);
  EXPECT_NEAR(s.mean_average_precision, ((1.0 + 2.0 / 3.0) / 2.0 + (1.0 / 3.0 + 0.5) / 2.0 + 0.0 + 1.0 + 0.2) / 5.0, 1e-15);
  EXPECT_NEAR(s.mean_average_precision, 0.49, 1e-12);
  EXPECT_DOUBLE_EQ(s.ns_score, 9.0 / 5.0);
}

TEST(ScoreRankings, PerfectRankingsOfGroupsOfFourScoreFour) {
  const std::vector<int> groups = {7, 7, 7, 7, 9, 9, 9, 9};
  std::vector<std::vector<int>> rankings(8);
  for (int q = 0; q < 8; ++q) {
    const int base = q < 4 ? 0 : 4, other = q < 4 ? 4 : 0;
    for (int i = base; i < base + 4; ++i)
      if (i != q) rankings[static_cast<std::size_t>(q)].push_back(i);
    for (int i = other; i < other + 4; ++i) rankings[static_cast<std::size_t>(q)].push_back(i);
  }
  const RetrievalScores s = ScoreRankings(rankings, groups);
  EXPECT_DOUBLE_EQ(s.ns_score, 4.0);
  EXPECT_DOUBLE_EQ(s.mean_average_precision, 1.0);
  EXPECT_DOUBLE_EQ(s.top1_accuracy, 1.0);
}

TEST(ScoreRankings, RefusesRankingsThatHoldTheQueryAnUnknownImageOrARepeat) {
  const std::vector<int> groups = {0, 0, 1};
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreRankings({{1, 2}, {1, 0}, {0, 1}}, groups); },
                                               {"query 1", "image 1", "the query itself"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreRankings({{1, 3}, {0}, {0}}, groups); }, {"image 3", "outside 0..2"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreRankings({{1, 1}, {0}, {0}}, groups); }, {"listed twice"}));
  EXPECT_TRUE(ThrowsWith<InvalidArgumentError>([&] { ScoreRankings({{1}}, groups); }, {"1 rankings for 3 images"}));
}

TEST(ReadImageGroups, SkipsTheHeaderAndKeepsTheFileOrder) {
  TempDir dir;
  WriteText(dir.file("groups.tsv"), "image\tgroup_id\nb.jpg\t3\n# comment\na photo.jpg\t-1\n");
  const std::vector<ImageGroup> g = ReadImageGroups(dir.file("groups.tsv"));
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].image, "b.jpg");
  EXPECT_EQ(g[0].group, 3);
  EXPECT_EQ(g[0].line, 2);
  EXPECT_EQ(g[1].image, "a photo.jpg");
  EXPECT_EQ(g[1].group, -1);
}

TEST(ReadImageGroups, NamesTheLineOfARepeatedImageOrABadGroup) {
  TempDir dir;
  WriteText(dir.file("twice.tsv"), "image\tgroup_id\na.jpg\t0\na.jpg\t1\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadImageGroups(dir.file("twice.tsv")); },
                                      {dir.file("twice.tsv") + ":3:", "listed twice", "line 2"}));
  WriteText(dir.file("bad.tsv"), "image\tgroup_id\na.jpg\tzero\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadImageGroups(dir.file("bad.tsv")); }, {dir.file("bad.tsv") + ":2:", "'zero'"}));
  WriteText(dir.file("spaces.tsv"), "a.jpg 0\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadImageGroups(dir.file("spaces.tsv")); }, {":1:", "1 field(s)"}));
  WriteText(dir.file("header.tsv"), "image\tgroup_id\n");
  EXPECT_TRUE(ThrowsWith<FormatError>([&] { ReadImageGroups(dir.file("header.tsv")); }, {"no 'image<TAB>group' rows"}));
  EXPECT_TRUE(ThrowsWith<IoError>([&] { ReadImageGroups(dir.file("missing.tsv")); }, {dir.file("missing.tsv")}));
}

}  // namespace
}  // namespace loopdetect
