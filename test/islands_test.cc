#include "loopdetect/islands.h"

#include <gtest/gtest.h>

namespace loopdetect {
namespace {

TEST(Islands, MatchesCloserThanTheGapJoinOneIslandWithSummedScoreAndBestFrame) {
  const std::vector<QueryResult> matches = {{12, 0.4}, {10, 0.5}, {11, 0.9}, {30, 0.35}, {32, 0.3}};
  const auto islands = ComputeIslands(matches, IslandOptions{3, 1});
  ASSERT_EQ(islands.size(), 2u);
  EXPECT_EQ(islands[0].first, 10u);
  EXPECT_EQ(islands[0].last, 12u);
  EXPECT_DOUBLE_EQ(islands[0].score, 1.8);
  EXPECT_EQ(islands[0].best_frame, 11u);
  EXPECT_EQ(islands[0].members.size(), 3u);
  EXPECT_EQ(islands[1].first, 30u);
  EXPECT_EQ(islands[1].last, 32u);  // gap 2 < 3 joins
  EXPECT_EQ(BestIsland(islands), &islands[0]);
}

TEST(Islands, AGapEqualToMaxIntragroupGapSplitsTheIsland) {
  const auto islands = ComputeIslands({{10, 0.5}, {13, 0.5}}, IslandOptions{3, 1});
  ASSERT_EQ(islands.size(), 2u);
}

TEST(Islands, IslandsSpanningFewerFramesThanTheMinimumAreDropped) {
  const auto islands = ComputeIslands({{10, 0.5}, {11, 0.5}, {40, 0.9}}, IslandOptions{3, 2});
  ASSERT_EQ(islands.size(), 1u);
  EXPECT_EQ(islands[0].first, 10u);
  EXPECT_TRUE(ComputeIslands({}, IslandOptions{}).empty());
  EXPECT_EQ(BestIsland({}), nullptr);
}

TEST(TemporalWindow, ConsecutiveOverlappingIslandsAccumulateEntries) {
  TemporalWindow window(3, 2);
  EXPECT_EQ(window.Update({100, 105, 1, 102, 1, {}}, 500), 1);
  EXPECT_EQ(window.Update({104, 108, 1, 106, 1, {}}, 501), 2);  // overlaps
  EXPECT_EQ(window.Update({111, 112, 1, 111, 1, {}}, 502), 3);  // 3 frames after: still consistent
  EXPECT_EQ(window.Update({114, 118, 1, 116, 1, {}}, 504), 4);  // query gap 2 tolerated
}

TEST(TemporalWindow, DistantIslandOrLateQueryRestartsTheCount) {
  TemporalWindow window(3, 2);
  window.Update({100, 105, 1, 102, 1, {}}, 500);
  EXPECT_EQ(window.Update({200, 201, 1, 200, 1, {}}, 501), 1);  // far island
  EXPECT_EQ(window.Update({201, 203, 1, 202, 1, {}}, 502), 2);
  EXPECT_EQ(window.Update({203, 204, 1, 203, 1, {}}, 505), 1);  // 3 frames since last query
  window.Reset();
  EXPECT_EQ(window.consistent_entries(), 0);
}

TEST(TemporalWindow, StateRoundTripsForCheckpoints) {
  TemporalWindow a(3, 2), b(3, 2);
  a.Update({100, 105, 1, 102, 1, {}}, 500);
  a.Update({104, 108, 1, 106, 1, {}}, 501);
  b.set_state(a.state());
  EXPECT_EQ(a.Update({107, 109, 1, 108, 1, {}}, 502), b.Update({107, 109, 1, 108, 1, {}}, 502));
}

}  // namespace
}  // namespace loopdetect
