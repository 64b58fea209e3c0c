#include "loopdetect/hbst_index.h"

#include <algorithm>
#include <limits>
#include <set>
#include <utility>

#include <gtest/gtest.h>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/errors.h"
#include "loopdetect/index/hbst_tree.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using internal::ChooseSplitBit;
using internal::HbstTree;

Descriptor256 WithBits(std::initializer_list<int> bits) {
  Descriptor256 d;
  for (const int b : bits) d.SetBit(b);
  return d;
}

// Oracle: fraction of `query`'s descriptors with a descriptor of `frame` within `max_distance`.
double BruteForceScore(const std::vector<Descriptor256>& query, const std::vector<Descriptor256>& frame, int max_distance) {
  if (query.empty()) return 0.0;
  int matched = 0;
  for (const auto& q : query)
    for (const auto& d : frame)
      if (HammingDistance(q, d) <= max_distance) {
        ++matched;
        break;
      }
  return static_cast<double>(matched) / static_cast<double>(query.size());
}

std::string SerializeIndex(const PlaceIndex& index) {
  internal::BinaryWriter out;
  index.Serialize(&out);
  return out.buffer();
}

void DeserializeIndex(PlaceIndex* index, const std::string& body) {
  internal::BinaryReader in(body.data(), body.size(), "checkpoint.bin");
  index->Deserialize(&in);
}

TEST(HbstSplitBit, PicksTheUnusedBitWithMeanClosestToHalfLowestOnTies) {
  // 10 descriptors: bit 3 set in 5 (mean 0.5), bit 9 in 5 (0.5), bit 7 in 4 (0.4), bit 1 in 9
  // (0.9), bit 20 in all (1.0).
  std::vector<Descriptor256> d(10);
  for (int i = 0; i < 10; ++i) {
    d[i].SetBit(20);
    if (i < 5) d[i].SetBit(3);
    if (i >= 5) d[i].SetBit(9);
    if (i % 2 == 0 && i < 8) d[i].SetBit(7);  // i = 0, 2, 4, 6
    if (i != 0) d[i].SetBit(1);
  }
  std::bitset<256> used;
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.1), 3);
  used.set(3);
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.1), 9);
  used.set(9);
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.1), 7);   // |0.4 - 0.5| = 0.1 <= 0.1
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.05), -1);  // 0.1 > 0.05
  used.set(7);
  // Bit 1 (0.9) is the only non-constant bit left; every other bit is all 0 or all 1 (20).
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.4), 1);
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.3), -1);
  used.set(1);
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.5), -1);  // no split leaves a side empty
  EXPECT_EQ(ChooseSplitBit(d.data(), 1, std::bitset<256>(), 0.5), -1);
}

TEST(HbstSplitBit, CountsBeyond255Descriptors) {
  // 600 descriptors (the counts pass the 8-bit packed counters' flush): bit 100 in 300 (0.5),
  // bit 5 in 299, bit 200 in 290, bit 7 in all 600.
  std::vector<Descriptor256> d(600);
  for (int i = 0; i < 600; ++i) {
    d[i].SetBit(7);
    if (i % 2 == 0) d[i].SetBit(100);
    if (i < 299) d[i].SetBit(5);
    if (i >= 310) d[i].SetBit(200);
  }
  std::bitset<256> used;
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.0), 100);
  used.set(100);
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.0), -1);  // 299/600 is not exactly half
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.01), 5);
  used.set(5);
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.02), 200);  // |290/600 - 0.5| = 0.0167
  EXPECT_EQ(ChooseSplitBit(d.data(), d.size(), used, 0.016), -1);
}

TEST(HbstTree, LeafSplitsIncrementallyOnTheHandComputedBits) {
  HbstOptions o;
  o.max_leaf_size = 4;
  o.split_balance_tolerance = 0.1;
  HbstTree tree(o);
  // Frame 0: bit 0 in 3/5, bits 1 and 2 in 2/5: all at |2 ones - 5| = 1, so bit 0 (lowest).
  const std::vector<Descriptor256> f0 = {WithBits({0}), WithBits({0, 1}), WithBits({1}), WithBits({2}), WithBits({0, 2})};
  tree.AddFrame(0, f0.data(), f0.size());
  ASSERT_EQ(tree.num_nodes(), 3u);
  EXPECT_EQ(tree.num_leaves(), 2u);
  EXPECT_EQ(tree.bit(0), 0);
  const std::uint32_t zero = tree.child(0, 0), one = tree.child(0, 1);
  ASSERT_TRUE(tree.is_leaf(zero));
  ASSERT_TRUE(tree.is_leaf(one));
  EXPECT_EQ(tree.depth(one), 1);
  auto features = [&](std::uint32_t node) {
    std::vector<std::pair<FrameId, std::uint32_t>> out;
    const auto leaf = tree.leaf(node);
    for (std::size_t i = 0; i < leaf.size; ++i) out.emplace_back(leaf.entries[i].frame, leaf.entries[i].feature);
    return out;
  };
  using V = std::vector<std::pair<FrameId, std::uint32_t>>;
  EXPECT_EQ(features(zero), (V{{0, 2}, {0, 3}}));
  EXPECT_EQ(features(one), (V{{0, 0}, {0, 1}, {0, 4}}));

  // Frame 1 grows leaf "bit 0 = 1" to 5: {0}, {0,1}, {0,2}, {0,1,5}, {0,2,5}. Bit 0 is used above;
  // bits 1, 2 and 5 are each in 2/5, so bit 1.
  const std::vector<Descriptor256> f1 = {WithBits({0, 1, 5}), WithBits({0, 2, 5})};
  tree.AddFrame(1, f1.data(), f1.size());
  ASSERT_EQ(tree.num_nodes(), 5u);
  ASSERT_FALSE(tree.is_leaf(one));
  EXPECT_EQ(tree.bit(one), 1);
  EXPECT_EQ(features(tree.child(one, 0)), (V{{0, 0}, {0, 4}, {1, 1}}));
  EXPECT_EQ(features(tree.child(one, 1)), (V{{0, 1}, {1, 0}}));
  EXPECT_EQ(features(zero), (V{{0, 2}, {0, 3}}));
  EXPECT_EQ(tree.Descend(WithBits({0, 1, 7})), tree.child(one, 1));
  EXPECT_EQ(tree.Descend(WithBits({2})), zero);

  // Same frames with max_depth 1: the second split is refused.
  o.max_depth = 1;
  HbstTree shallow(o);
  shallow.AddFrame(0, f0.data(), f0.size());
  shallow.AddFrame(1, f1.data(), f1.size());
  EXPECT_EQ(shallow.num_nodes(), 3u);
  EXPECT_EQ(shallow.leaf(shallow.child(0, 1)).size, 5u);
}

TEST(HbstTree, UnbalancedLeafStaysWhole) {
  HbstOptions o;
  o.max_leaf_size = 4;
  o.split_balance_tolerance = 0.25;
  HbstTree tree(o);
  // Every bit is in 1 of 5 descriptors: |mean - 0.5| = 0.3 > 0.25.
  const std::vector<Descriptor256> f = {WithBits({0}), WithBits({1}), WithBits({2}), WithBits({3}), WithBits({4})};
  tree.AddFrame(0, f.data(), f.size());
  EXPECT_EQ(tree.num_nodes(), 1u);
  EXPECT_EQ(tree.leaf(0).size, 5u);
  o.split_balance_tolerance = 0.3;
  HbstTree looser(o);
  looser.AddFrame(0, f.data(), f.size());
  EXPECT_EQ(looser.bit(0), 0);
}

TEST(HbstIndex, SingleLeafMatchesAndVotesEqualBruteForce) {
  HbstOptions o;
  o.max_leaf_size = 1 << 30;  // never split: every descriptor is compared with every other
  o.max_distance = 25;
  auto index = MakeHbstIndex(o);
  const auto frames = test::ClusteredImages(30, 60, 40, 7);
  for (const auto& f : frames) index->Add(index->Describe(f));
  const auto queries = test::ClusteredImages(5, 80, 40, 7);  // same prototypes, new noise
  int nonzero = 0;
  for (const auto& q : queries) {
    const IndexedFrame described = index->Describe(q);
    std::vector<QueryResult> expected;
    for (FrameId f = 0; f < frames.size(); ++f) {
      const double s = BruteForceScore(q, frames[f], o.max_distance);
      if (s > 0) expected.push_back({f, s});
    }
    std::sort(expected.begin(), expected.end(),
              [](const QueryResult& a, const QueryResult& b) { return a.score > b.score || (a.score == b.score && a.frame < b.frame); });
    nonzero += static_cast<int>(expected.size());
    EXPECT_EQ(index->Query(described, 1000, 1000), expected);
    // max_results and max_frame cut the same ranking.
    std::vector<QueryResult> first3(expected.begin(), expected.begin() + std::min<std::size_t>(3, expected.size()));
    EXPECT_EQ(index->Query(described, 3, 1000), first3);
    std::vector<QueryResult> upto10;
    for (const auto& r : expected)
      if (r.frame <= 10) upto10.push_back(r);
    EXPECT_EQ(index->Query(described, 1000, 10), upto10);
    for (FrameId f = 0; f < frames.size(); ++f) {
      EXPECT_EQ(index->ScoreAdded(described, f), BruteForceScore(q, frames[f], o.max_distance));
      EXPECT_EQ(index->Score(described, index->Describe(frames[f])), BruteForceScore(q, frames[f], o.max_distance));
    }
  }
  EXPECT_GT(nonzero, 20);  // the oracle is not trivially empty
  EXPECT_TRUE(index->Query(index->Describe(queries[0]), 0, 1000).empty());
  EXPECT_TRUE(index->Query(index->Describe(queries[0]), 10, -1).empty());
  EXPECT_TRUE(index->Query(index->Describe({}), 10, 1000).empty());
}

TEST(HbstIndex, EqualScoresRankLowerFrameFirst) {
  auto index = MakeHbstIndex();
  const auto frames = test::ClusteredImages(1, 50, 50, 3);
  index->Add(index->Describe(frames[0]));
  index->Add(index->Describe(frames[0]));
  const auto results = index->Query(index->Describe(frames[0]), 10, 10);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0], (QueryResult{0, 1.0}));
  EXPECT_EQ(results[1], (QueryResult{1, 1.0}));
}

// Frames of random descriptors, half of each shared (with a few flipped bits) with the previous
// frame, so that neighbours exist across frames; enough of them that the tree splits deeply.
std::vector<std::vector<Descriptor256>> OverlappingFrames(int count, int per_frame, std::uint64_t seed) {
  internal::Random rng(seed);
  std::vector<std::vector<Descriptor256>> frames(static_cast<std::size_t>(count));
  for (int f = 0; f < count; ++f) {
    for (int i = 0; i < per_frame; ++i) {
      Descriptor256 d = test::RandomDescriptor(rng);
      if (f > 0 && i % 2 == 0) {
        d = frames[f - 1][static_cast<std::size_t>(i)];
        for (int flip = 0; flip < 4; ++flip) {
          const int bit = static_cast<int>(rng.Below(256));
          d.words[bit >> 6] ^= std::uint64_t{1} << (bit & 63);
        }
      }
      frames[f].push_back(d);
    }
  }
  return frames;
}

TEST(HbstIndex, EveryFrameFindsItsOwnCopyFirst) {
  HbstOptions o;
  o.max_leaf_size = 20;
  auto index = MakeHbstIndex(o);
  const auto frames = OverlappingFrames(60, 150, 11);
  for (const auto& f : frames) index->Add(index->Describe(f));
  for (FrameId f = 0; f < frames.size(); ++f) {
    const IndexedFrame q = index->Describe(frames[f]);
    const auto results = index->Query(q, 5, static_cast<std::int64_t>(frames.size()) - 1);
    ASSERT_FALSE(results.empty());
    EXPECT_EQ(results[0].frame, f);
    EXPECT_EQ(results[0].score, 1.0);
    for (const auto& r : results) {
      EXPECT_GT(r.score, 0.0);
      EXPECT_EQ(index->ScoreAdded(q, r.frame), r.score);  // same pairs as Query
    }
    for (std::size_t r = 1; r < results.size(); ++r) EXPECT_LE(results[r].score, results[r - 1].score);
  }
  EXPECT_GT(index->MemoryBytes(), frames.size() * 150 * sizeof(Descriptor256));
}

TEST(HbstIndex, FramesDescribedBeforeLaterAddsGiveTheSameResults) {
  // Describe's groups name the leaves of the tree at the time; queries and adds continue the
  // descent from there, so a frame described before splits (or not described at all: no
  // groups) must give what a fresh description gives.
  HbstOptions o;
  o.max_leaf_size = 8;
  auto index = MakeHbstIndex(o), fresh_index = MakeHbstIndex(o);
  const auto frames = OverlappingFrames(40, 80, 21);
  for (int f = 0; f < 5; ++f) {
    index->Add(index->Describe(frames[f]));
    fresh_index->Add(fresh_index->Describe(frames[f]));
  }
  std::vector<IndexedFrame> early;
  for (const auto& f : frames) early.push_back(index->Describe(f));
  for (std::size_t f = 5; f < 30; ++f) {
    index->Add(early[f]);  // stale groups
    fresh_index->Add(fresh_index->Describe(frames[f]));
  }
  EXPECT_EQ(SerializeIndex(*index), SerializeIndex(*fresh_index));
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const IndexedFrame fresh = index->Describe(frames[f]);
    EXPECT_FALSE(fresh.groups == early[f].groups);  // the tree did split under them
    IndexedFrame bare;
    bare.descriptors = frames[f];
    const auto expected = index->Query(fresh, 10, 100);
    ASSERT_FALSE(expected.empty());
    EXPECT_EQ(index->Query(early[f], 10, 100), expected);
    EXPECT_EQ(index->Query(bare, 10, 100), expected);
    EXPECT_EQ(index->ScoreAdded(early[f], 3), index->ScoreAdded(fresh, 3));
    EXPECT_EQ(index->Score(early[f], early[3]), index->Score(fresh, index->Describe(frames[3])));
  }
}

TEST(HbstIndex, GroupsAreTheLeavesHoldingTheFrame) {
  HbstOptions o;
  o.max_leaf_size = 16;
  auto index = MakeHbstIndex(o);
  HbstTree tree(o);  // the same tree, grown alongside, to read the leaves
  const auto frames = OverlappingFrames(40, 100, 5);
  for (FrameId f = 0; f < frames.size(); ++f) {
    index->Add(index->Describe(frames[f]));
    tree.AddFrame(f, frames[f].data(), frames[f].size());
  }
  ASSERT_GT(tree.num_leaves(), 100u);
  // Oracle: scan every leaf for the entries of each frame.
  std::vector<std::set<std::pair<std::uint32_t, std::uint32_t>>> expected(frames.size());  // (leaf, feature)
  for (std::uint32_t n = 0; n < tree.num_nodes(); ++n) {
    if (!tree.is_leaf(n)) continue;
    const auto leaf = tree.leaf(n);
    for (std::size_t i = 0; i < leaf.size; ++i) {
      EXPECT_EQ(leaf.entries[i].descriptor, frames[leaf.entries[i].frame][leaf.entries[i].feature]);
      expected[leaf.entries[i].frame].emplace(n, leaf.entries[i].feature);
    }
  }
  for (FrameId f = 0; f < frames.size(); ++f) {
    const FeatureVector g = index->Groups(f);
    ASSERT_EQ(g.offsets.size(), g.nodes.size() + 1);
    std::set<std::pair<std::uint32_t, std::uint32_t>> got;
    for (std::size_t k = 0; k < g.num_nodes(); ++k) {
      if (k > 0) {
        EXPECT_LT(g.nodes[k - 1], g.nodes[k]);
      }
      for (const std::uint32_t* p = g.begin_of(k); p != g.end_of(k); ++p) {
        if (p != g.begin_of(k)) {
          EXPECT_LT(*(p - 1), *p);
        }
        got.emplace(g.nodes[k], *p);
      }
    }
    EXPECT_EQ(g.feature_indices.size(), frames[f].size());
    EXPECT_EQ(got, expected[f]);
    EXPECT_EQ(index->Describe(frames[f]).groups, g);  // a query described now groups the same way
  }
  const IndexedFrame empty = index->Describe({});
  EXPECT_TRUE(empty.groups.nodes.empty() && empty.groups.offsets.empty() && empty.groups.feature_indices.empty());
  EXPECT_THROW(index->Groups(static_cast<FrameId>(frames.size())), InvalidArgumentError);
  EXPECT_THROW(index->ScoreAdded(empty, static_cast<FrameId>(frames.size())), InvalidArgumentError);
}

TEST(HbstIndex, SerializeRoundTripGivesIdenticalResults) {
  HbstOptions o;
  o.max_leaf_size = 24;
  auto index = MakeHbstIndex(o);
  const auto frames = OverlappingFrames(50, 120, 9);
  for (const auto& f : frames) index->Add(index->Describe(f));
  const std::string body = SerializeIndex(*index);

  auto loaded = MakeHbstIndex(o);
  loaded->Add(loaded->Describe(frames[3]));  // replaced by the load
  DeserializeIndex(loaded.get(), body);
  ASSERT_EQ(loaded->size(), frames.size());
  EXPECT_EQ(loaded->Description(), index->Description());
  EXPECT_EQ(SerializeIndex(*loaded), body);
  const auto queries = OverlappingFrames(51, 120, 9);  // frame 50 is new, overlapping frame 49
  for (const auto& q : queries) {
    const IndexedFrame a = index->Describe(q), b = loaded->Describe(q);
    EXPECT_EQ(a.groups, b.groups);
    EXPECT_EQ(index->Query(a, 20, 1000), loaded->Query(b, 20, 1000));
  }
  for (FrameId f = 0; f < frames.size(); ++f) EXPECT_EQ(index->Groups(f), loaded->Groups(f));
  // Both keep growing identically.
  index->Add(index->Describe(queries.back()));
  loaded->Add(loaded->Describe(queries.back()));
  EXPECT_EQ(index->Query(index->Describe(queries[49]), 20, 1000), loaded->Query(loaded->Describe(queries[49]), 20, 1000));

  auto empty = MakeHbstIndex(o);
  DeserializeIndex(loaded.get(), SerializeIndex(*empty));
  EXPECT_EQ(loaded->size(), 0u);
  EXPECT_TRUE(loaded->Query(loaded->Describe(frames[0]), 10, 100).empty());
}

TEST(HbstIndex, DeserializeRefusesAnotherDescriptionAndCorruptBodies) {
  HbstOptions o;
  auto index = MakeHbstIndex(o);
  const auto frames = OverlappingFrames(5, 50, 1);
  for (const auto& f : frames) index->Add(index->Describe(f));
  const std::string body = SerializeIndex(*index);

  for (int field = 0; field < 4; ++field) {
    HbstOptions other = o;
    if (field == 0) other.max_leaf_size = 101;
    if (field == 1) other.max_distance = 26;
    if (field == 2) other.max_depth = 49;
    if (field == 3) other.split_balance_tolerance = 0.1000001;
    auto different = MakeHbstIndex(other);
    EXPECT_NE(different->Description(), index->Description());
    EXPECT_THROW(DeserializeIndex(different.get(), body), FormatError);
    EXPECT_EQ(different->size(), 0u);
  }
  auto same = MakeHbstIndex(o);
  try {
    DeserializeIndex(same.get(), body.substr(0, body.size() - 7));
    ADD_FAILURE() << "truncated body accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint.bin"), std::string::npos) << e.what();
  }
  // Every truncation fails cleanly (the descriptors come last, so even a cut inside them is seen).
  for (std::size_t cut = 0; cut < body.size(); cut += 7) {
    auto fresh = MakeHbstIndex(o);
    EXPECT_THROW(DeserializeIndex(fresh.get(), body.substr(0, cut)), FormatError) << cut;
  }
  // Offsets that do not cover the descriptors: bump the last offset (just before the descriptor
  // count and the descriptors).
  std::string corrupt = body;
  const std::size_t descriptor_bytes = 8 + 5 * 50 * sizeof(Descriptor256);
  corrupt[corrupt.size() - descriptor_bytes - 8] ^= 1;
  EXPECT_THROW(DeserializeIndex(same.get(), corrupt), FormatError);
  EXPECT_EQ(same->size(), 0u);  // a failed load leaves the index as it was
}

TEST(HbstIndex, DescriptionListsEveryOption) {
  HbstOptions o;
  o.max_leaf_size = 64;
  o.max_distance = 30;
  o.max_depth = 20;
  o.split_balance_tolerance = 0.125;
  auto index = MakeHbstIndex(o);
  EXPECT_EQ(index->Description(), "hbst max_leaf_size=64 max_distance=30 max_depth=20 split_balance_tolerance=0.125");
  EXPECT_EQ(index->method(), IndexMethod::kHbst);
}

TEST(HbstOptions, CheckListsEveryBadField) {
  HbstOptions o;
  EXPECT_NO_THROW(o.Check());
  o.max_leaf_size = 0;
  o.max_distance = 257;
  o.max_depth = -1;
  o.split_balance_tolerance = 0.6;
  try {
    o.Check();
    ADD_FAILURE() << "bad options accepted";
  } catch (const InvalidArgumentError& e) {
    const std::string what = e.what();
    for (const char* field : {"max_leaf_size", "max_distance", "max_depth", "split_balance_tolerance"})
      EXPECT_NE(what.find(field), std::string::npos) << field << " missing from: " << what;
  }
  EXPECT_THROW(MakeHbstIndex(o), InvalidArgumentError);
  HbstOptions nan;
  nan.split_balance_tolerance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(nan.Check(), InvalidArgumentError);
  HbstOptions negative;
  negative.max_distance = -1;
  EXPECT_THROW(negative.Check(), InvalidArgumentError);
}

}  // namespace
}  // namespace loopdetect
