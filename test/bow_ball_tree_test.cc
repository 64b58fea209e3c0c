// BowBallTree: its k nearest frames are the brute-force ranking by Score(kL2) over every frame
// (ties by frame id, frames sharing no word at score 0), and on clustered bags it computes fewer
// distances than there are frames.
#include <algorithm>
#include <vector>

#include <gtest/gtest.h>

#include "loopdetect/bow_ball_tree.h"
#include "loopdetect/core/random.h"
#include "loopdetect/errors.h"
#include "loopdetect/scoring.h"

namespace loopdetect {
namespace {

BowVector RandomBag(internal::Random& random, int vocabulary, int words) {
  std::vector<WordId> ids;
  while (static_cast<int>(ids.size()) < words) {
    const auto w = static_cast<WordId>(random.Below(static_cast<std::uint64_t>(vocabulary)));
    if (std::find(ids.begin(), ids.end(), w) == ids.end()) ids.push_back(w);
  }
  std::sort(ids.begin(), ids.end());
  BowVector b;
  for (WordId w : ids) b.entries.push_back({w, 0.05 + random.Uniform()});
  Normalize(NormType::kL1, &b);  // as an L1-scoring vocabulary gives them: the tree re-normalises
  return b;
}

// Every frame by Score(kL2) of the L2-normalised bags, best first, ties by lower id; the first k.
std::vector<QueryResult> BruteForce(const std::vector<BowVector>& bows, const BowVector& query, std::size_t k,
                                    std::size_t frames = static_cast<std::size_t>(-1)) {
  BowVector q = query;
  Normalize(NormType::kL2, &q);
  std::vector<QueryResult> all;
  for (std::size_t i = 0; i < std::min(frames, bows.size()); ++i) {
    BowVector b = bows[i];
    Normalize(NormType::kL2, &b);
    all.push_back({static_cast<FrameId>(i), Score(ScoringType::kL2, q, b)});
  }
  std::sort(all.begin(), all.end(), [](const QueryResult& a, const QueryResult& b) { return a.score > b.score || (a.score == b.score && a.frame < b.frame); });
  all.resize(std::min(k, all.size()));
  return all;
}

TEST(BowBallTree, ReturnsTheBruteForceRankingForEveryKAndLeafSize) {
  internal::Random random(3);
  std::vector<BowVector> bows;
  for (int i = 0; i < 400; ++i) bows.push_back(RandomBag(random, 600, 5 + static_cast<int>(random.Below(40))));
  bows.push_back(bows[17]);   // a duplicate: ties broken by frame id
  bows.push_back(BowVector());  // an empty bag: score 0 against everything
  for (int leaf : {1, 4, 16, 1000}) {
    BowBallTreeOptions o;
    o.leaf_size = leaf;
    const BowBallTree tree(bows, o);
    ASSERT_EQ(tree.size(), bows.size());
    for (int q = 0; q < 30; ++q) {
      const BowVector query = q == 0 ? bows[17] : q == 1 ? BowVector() : RandomBag(random, 600, 20);
      for (int k : {1, 5, 50, 1000}) {
        const std::vector<QueryResult> got = tree.Query(query, k);
        const std::vector<QueryResult> want = BruteForce(bows, query, static_cast<std::size_t>(k));
        ASSERT_EQ(got, want) << "leaf " << leaf << " query " << q << " k " << k;
        // Against its past only: frames 0 .. 99.
        ASSERT_EQ(tree.Query(query, k, 99), BruteForce(bows, query, static_cast<std::size_t>(k), 100)) << leaf << " " << q << " " << k;
      }
    }
  }
}

TEST(BowBallTree, PrunesOnClusteredBags) {
  // 20 places, 30 noisy views each (a view keeps each of its place's 40 words with p = 0.8 and
  // adds 4 random ones): a query near one place should open few balls.
  internal::Random random(5);
  std::vector<BowVector> places;
  for (int p = 0; p < 20; ++p) places.push_back(RandomBag(random, 5000, 40));
  const auto view = [&](const BowVector& place) {
    BowVector v;
    for (const BowEntry& e : place.entries)
      if (random.Uniform() < 0.8) v.entries.push_back(e);
    for (int extra = 0; extra < 4; ++extra) v.entries.push_back({static_cast<WordId>(random.Below(5000)), 0.02});
    std::sort(v.entries.begin(), v.entries.end(), [](const BowEntry& a, const BowEntry& b) { return a.word < b.word; });
    v.entries.erase(std::unique(v.entries.begin(), v.entries.end(), [](const BowEntry& a, const BowEntry& b) { return a.word == b.word; }),
                    v.entries.end());
    return v;
  };
  std::vector<BowVector> bows;
  for (int i = 0; i < 600; ++i) bows.push_back(view(places[static_cast<std::size_t>(i % 20)]));
  const BowBallTree tree(bows);
  std::size_t distances = 0;
  for (int q = 0; q < 20; ++q) {
    const BowVector query = view(places[static_cast<std::size_t>(q)]);
    BallTreeQueryStats stats;
    const std::vector<QueryResult> got = tree.Query(query, 5, -1, &stats);
    ASSERT_EQ(got, BruteForce(bows, query, 5)) << q;
    for (const QueryResult& r : got) EXPECT_EQ(r.frame % 20, static_cast<FrameId>(q));  // the query's own place
    distances += stats.distances;
  }
  // Fewer than brute force's one per frame, centres included. Not far fewer: balls holding two
  // places are as wide as the space (bags of different places are all about sqrt(2) apart), so
  // only balls within one place prune.
  EXPECT_LT(distances / 20, bows.size()) << "mean distances per query";
}

TEST(BowBallTree, EmptyTreesZeroKAndBadOptions) {
  const BowBallTree empty(std::vector<BowVector>{});
  EXPECT_TRUE(empty.Query(BowVector(), 3).empty());
  internal::Random random(1);
  const BowBallTree tree(std::vector<BowVector>{RandomBag(random, 50, 5)});
  EXPECT_TRUE(tree.Query(BowVector(), 0).empty());
  EXPECT_THROW(tree.Query(BowVector(), -1), InvalidArgumentError);
  BowBallTreeOptions o;
  o.leaf_size = 0;
  EXPECT_THROW(o.Check(), InvalidArgumentError);
}

}  // namespace
}  // namespace loopdetect
