// The decision chain of LoopDetector::Process, one test per status, on stub inputs: hand-made
// features over a hand-made 64-word vocabulary, fed through Process(Features, timestamp) with the
// DLoopDetector defaults (LoopDetectorOptions{}; a test changes only what it names). Every expected
// value is worked out by hand in the comments (TF-IDF bags, L1 scores, islands, the temporal
// window, the epipolar geometry), never copied from a run.
//
//   status                   reached when (checked in this order)                       test
//   kNoFeatures              the frame has no feature (before anything else)            NoFeatures
//   kCloseMatchesOnly        no frame is older than dislocal_s = 2 s                    CloseMatchesOnly
//   kNoDatabaseResults       no eligible frame shares a word with the query             NoDatabaseResults
//   kLowExpectedScore        score against the previous frame < min_nss_factor = 0.005  LowExpectedScore
//   kLowScores               every nss = score / expected < alpha = 0.3                 LowScores
//   kNoIsland                every island spans < islands.min_matches_per_group frames  NoIsland
//   kNoTemporalConsistency   consistent entries <= k = 3                                NoTemporalConsistency
//   kFailedGeometry          words agree, < 12 fundamental-matrix inliers               FailedGeometry
//   kLoop                    > k consistent entries and >= 12 inliers                   Loop
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "loopdetect/core/random.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {
namespace {

// --- the tiny vocabulary ---------------------------------------------------------------------
// A complete tree of branching 4 and depth 3 (64 words) whose walks can be followed by hand. Of a
// descriptor's four 64-bit words, word 0 names the child taken at depth 1, word 1 at depth 2,
// word 2 at depth 3 (child c: the 16 bits 16c..16c+15 set); word 3 is free (the landmark id). A
// node at depth d carries the codes of its path in words 0..d-1 and zeros after them. At each
// level the siblings differ only in that level's word, where the child on the descriptor's path
// is 0 bits away and every other child 32: the walk follows the path to the word
// w = 16 c1 + 4 c2 + c3. With direct_index_levels_up = 2 the direct index is at depth 1, so
// verification compares two features only when their words have the same c1 = w / 16.
constexpr int kBranching = 4;
constexpr int kLevels = 3;
constexpr int kWords = 64;

std::uint64_t Code(int child) { return std::uint64_t{0xFFFF} << (16 * child); }

Descriptor256 MakeDescriptor(std::uint64_t w0, std::uint64_t w1, std::uint64_t w2, std::uint64_t w3) {
  Descriptor256 d;
  d.words = {w0, w1, w2, w3};
  return d;
}

// The descriptor of landmark `landmark` (its id, in word 3) whose word is `word`.
Descriptor256 WordDescriptor(WordId word, std::uint64_t landmark) {
  const auto c1 = static_cast<int>(word / 16), c2 = static_cast<int>(word / 4 % 4), c3 = static_cast<int>(word % 4);
  return MakeDescriptor(Code(c1), Code(c2), Code(c3), landmark);
}

// Word weights (IDF) are 1 except those listed.
std::shared_ptr<const Vocabulary> TinyVocabulary(const std::map<WordId, double>& idf = {}) {
  std::vector<VocabularyNodeRecord> records(1);  // the root
  for (int c1 = 0; c1 < kBranching; ++c1) {
    const auto n1 = static_cast<std::int64_t>(records.size());
    records.push_back({0, MakeDescriptor(Code(c1), 0, 0, 0), 0.0, -1});
    for (int c2 = 0; c2 < kBranching; ++c2) {
      const auto n2 = static_cast<std::int64_t>(records.size());
      records.push_back({n1, MakeDescriptor(Code(c1), Code(c2), 0, 0), 0.0, -1});
      for (int c3 = 0; c3 < kBranching; ++c3) {
        const auto word = static_cast<WordId>(16 * c1 + 4 * c2 + c3);
        const auto it = idf.find(word);
        const double weight = it == idf.end() ? 1.0 : it->second;
        records.push_back({n2, MakeDescriptor(Code(c1), Code(c2), Code(c3), 0), weight, word});
      }
    }
  }
  return std::make_shared<const Vocabulary>(
      Vocabulary::FromNodes(kBranching, kLevels, WeightingType::kTfIdf, ScoringType::kL1, records, "tiny vocabulary"));
}

// --- frames from word lists -------------------------------------------------------------------
class DecisionChain : public testing::Test {
 protected:
  // One feature per entry of `words` (a word listed twice is seen twice: tf 2), each a landmark of
  // its own; keypoints on a diagonal (frames built here are never verified).
  Features Frame(const std::vector<WordId>& words) {
    Features f;
    f.image_width = 640;
    f.image_height = 480;
    for (const WordId w : words) {
      Keypoint k;
      k.x = k.y = static_cast<float>(10 * f.keypoints.size() + 10);
      k.size = 31.f;
      f.keypoints.push_back(k);
      f.descriptors.push_back(WordDescriptor(w, next_landmark_++));
    }
    return f;
  }

  std::uint64_t next_landmark_ = 1;
};

// Nothing was looked up: every field that explains a decision keeps its default.
void ExpectNotQueried(const DetectionResult& r) {
  EXPECT_EQ(r.match, -1);
  EXPECT_EQ(r.candidate, -1);
  EXPECT_EQ(r.score, 0.0);
  EXPECT_EQ(r.expected_score, 0.0);
  EXPECT_EQ(r.nss, 0.0);
  EXPECT_EQ(r.island_first, -1);
  EXPECT_EQ(r.island_last, -1);
  EXPECT_EQ(r.consistent_entries, 0);
  EXPECT_EQ(r.candidates_verified, 0);
}

constexpr double kExact = 1e-9;

TEST_F(DecisionChain, TheTinyVocabularyWalksEveryDescriptorToItsWordAndWeighsByTfIdf) {
  const auto vocabulary = TinyVocabulary({{1, 2.0}});
  for (WordId w = 0; w < kWords; ++w) {
    NodeId node = 0;
    EXPECT_EQ(vocabulary->TransformOne(WordDescriptor(w, 0xDEADBEEF), 2, &node), w);
    EXPECT_EQ(vocabulary->depth(node), 1) << w;  // the direct-index node: the level-1 node c1
    EXPECT_EQ(vocabulary->node_descriptor(node).words[0], Code(static_cast<int>(w / 16))) << w;
  }
  // Words 0, 0, 1 (idf 1 and 2): raw 2 (tf 2 x idf 1) and 2 (tf 1 x idf 2), L1-normalised 1/2, 1/2.
  const BowVector bow = vocabulary->Transform({WordDescriptor(0, 1), WordDescriptor(0, 2), WordDescriptor(1, 3)});
  ASSERT_EQ(bow.size(), 2u);
  EXPECT_EQ(bow.WeightOf(0), 0.5);
  EXPECT_EQ(bow.WeightOf(1), 0.5);
}

// A blank frame is not queried (before every other check: also as the very first frame, which
// would otherwise be close_matches_only), yet it is added to the database and becomes the
// previous frame: the next frame scores 0 against it.
TEST_F(DecisionChain, NoFeatures) {
  constexpr WordId A = 0;
  LoopDetector detector(TinyVocabulary(), LoopDetectorOptions{});
  const DetectionResult r0 = detector.Process(Features{}, 0.0);
  EXPECT_EQ(r0.status, DetectionStatus::kNoFeatures);
  EXPECT_EQ(r0.num_features, 0);
  ExpectNotQueried(r0);
  // Frame 1, t = 10: its only eligible frame (0) has an empty bag.
  EXPECT_EQ(detector.Process(Frame({A}), 10.0).status, DetectionStatus::kNoDatabaseResults);
  // Frame 2, t = 20: frame 1 (A) is eligible and would match, but there is nothing to query with.
  const DetectionResult r2 = detector.Process(Features{}, 20.0);
  EXPECT_EQ(r2.status, DetectionStatus::kNoFeatures);
  ExpectNotQueried(r2);
  // Frame 3 = {A}, t = 30: matches frame 1 (score 1), but its previous frame is the blank 2:
  // expected score 0 < 0.005.
  const DetectionResult r3 = detector.Process(Frame({A}), 30.0);
  EXPECT_EQ(r3.status, DetectionStatus::kLowExpectedScore);
  EXPECT_EQ(r3.candidate, 1);
  EXPECT_NEAR(r3.score, 1.0, kExact);
  EXPECT_EQ(r3.expected_score, 0.0);
  EXPECT_EQ(detector.num_frames(), 4u);
  EXPECT_EQ(detector.index().size(), 4u);
}

// Six identical frames 0.5 s apart: a frame is eligible only when strictly older than
// dislocal_s = 2 s (DLoopDetector counts dislocal in frames: ids < query - dislocal), so frames at
// t = 0 .. 2.0 have none (at t = 2.0 frame 0 is exactly 2 s old: still too close).
TEST_F(DecisionChain, CloseMatchesOnly) {
  constexpr WordId A = 0;
  LoopDetector detector(TinyVocabulary(), LoopDetectorOptions{});
  for (int i = 0; i <= 4; ++i) {
    const DetectionResult r = detector.Process(Frame({A}), 0.5 * i);
    EXPECT_EQ(r.status, DetectionStatus::kCloseMatchesOnly) << i;
    EXPECT_EQ(r.num_features, 1) << i;
    ExpectNotQueried(r);
  }
  // t = 2.5: frame 0 is 2.5 s old and identical (score 1, nss 1 / 1): the chain goes on.
  const DetectionResult r5 = detector.Process(Frame({A}), 2.5);
  EXPECT_EQ(r5.status, DetectionStatus::kNoTemporalConsistency);
  EXPECT_EQ(r5.candidate, 0);
}

// Frames sharing words exist, but only within dislocal_s of the query.
TEST_F(DecisionChain, NoDatabaseResults) {
  constexpr WordId A = 0, B = 1, C = 2;
  LoopDetector detector(TinyVocabulary(), LoopDetectorOptions{});
  detector.Process(Frame({A}), 0.0);
  // Frame 1 = {B}, t = 9: eligible frame 0 = {A} shares no word.
  const DetectionResult r1 = detector.Process(Frame({B}), 9.0);
  EXPECT_EQ(r1.status, DetectionStatus::kNoDatabaseResults);
  ExpectNotQueried(r1);
  // Frame 2 = {B, C}, t = 10: frame 1 shares B but is 1 s old; frame 0 (10 s) shares nothing.
  const DetectionResult r2 = detector.Process(Frame({B, C}), 10.0);
  EXPECT_EQ(r2.status, DetectionStatus::kNoDatabaseResults);
  ExpectNotQueried(r2);
}

// idf A = 1, B = C = 255. Bags (L1-normalised TF-IDF): frame 0 = {B: 1}; frame 1 = {A, C} =
// {A: 1/256, C: 255/256}; frame 2 = {A, B} = {A: 1/256, B: 255/256}. L1 score
// s(a, b) = 1 - 1/2 sum |a_w - b_w|.
TEST_F(DecisionChain, LowExpectedScore) {
  constexpr WordId A = 0, B = 1, C = 2;
  LoopDetector detector(TinyVocabulary({{B, 255.0}, {C, 255.0}}), LoopDetectorOptions{});
  detector.Process(Frame({B}), 0.0);
  EXPECT_EQ(detector.Process(Frame({A, C}), 10.0).status, DetectionStatus::kNoDatabaseResults);  // 0 shares nothing
  // Frame 2, t = 11, eligible: frame 0. s(2, 0) = 1 - 1/2 (1/256 + 1/256) = 255/256; expected
  // score s(2, 1) = 1 - 1/2 (0 + 255/256 + 255/256) = 1/256 = 0.0039 < 0.005.
  const DetectionResult r2 = detector.Process(Frame({A, B}), 11.0);
  EXPECT_EQ(r2.status, DetectionStatus::kLowExpectedScore);
  EXPECT_EQ(r2.candidate, 0);
  EXPECT_NEAR(r2.score, 255.0 / 256.0, kExact);
  EXPECT_NEAR(r2.expected_score, 1.0 / 256.0, kExact);
  EXPECT_EQ(r2.match, -1);
  EXPECT_EQ(r2.island_first, -1);
  EXPECT_EQ(r2.consistent_entries, 0);
  // The same bag again at t = 12 (eligible: frame 0 only; frame 1 at t = 10 is exactly 2 s old):
  // its previous frame is identical, expected score 1, nss 255/256 >= 0.3, and the chain goes on.
  const DetectionResult r3 = detector.Process(Frame({A, B}), 12.0);
  EXPECT_EQ(r3.status, DetectionStatus::kNoTemporalConsistency);
  EXPECT_NEAR(r3.expected_score, 1.0, kExact);
  EXPECT_NEAR(r3.nss, 255.0 / 256.0, kExact);
  EXPECT_EQ(r3.island_first, 0);
  EXPECT_EQ(r3.island_last, 0);
  EXPECT_EQ(r3.consistent_entries, 1);
}

// idf A = 1, B = 2, C = 4, E = 2, F = 7, X = 13 (weights chosen so that every bag weight is a
// dyadic fraction: the database keeps weights as float, and these are exact).
//   frame 0 (t = 0)   o1 = {A, F}       raw 1, 7      / 8  = {A: 1/8, F: 7/8}
//   frame 1 (t = 1)   o2 = {A, B, X}    raw 1, 2, 13  / 16 = {A: 1/16, B: 1/8, X: 13/16}
//   frame 2 (t = 10)  p  = {B, C, E}    raw 2, 4, 2   / 8  = {B: 1/4, C: 1/2, E: 1/4}
//   frame 3 (t = 11)  q  = {A, A, B, C} raw 2, 2, 4   / 8  = {A: 1/4, B: 1/4, C: 1/2}
// q's eligible frames (older than t - 2 = 9): o1, o2. With s(a, b) = 1 - 1/2 sum |a_w - b_w|:
//   s(q, o1) = 1 - 1/2 (|1/4 - 1/8| + 1/4 + 1/2 + 7/8)             = 1 - 7/8   = 1/8
//   s(q, o2) = 1 - 1/2 (|1/4 - 1/16| + |1/4 - 1/8| + 1/2 + 13/16)  = 1 - 13/16 = 3/16
//   expected = s(q, p) = 1 - 1/2 (1/4 + 0 + 0 + 1/4)               = 3/4
//   nss(o2) = (3/16) / (3/4) = 1/4 < 0.3, nss(o1) = (1/8) / (3/4) = 1/6 < 0.3: no result left.
TEST_F(DecisionChain, LowScores) {
  constexpr WordId A = 0, B = 1, C = 2, E = 3, F = 4, X = 5;
  LoopDetector detector(TinyVocabulary({{B, 2.0}, {C, 4.0}, {E, 2.0}, {F, 7.0}, {X, 13.0}}), LoopDetectorOptions{});
  detector.Process(Frame({A, F}), 0.0);
  detector.Process(Frame({A, B, X}), 1.0);
  // p itself (eligible o1, o2) shares B with o2: s(p, o2) = 1 - 1/2 (1/16 + 1/8 + 1/2 + 1/4 + 13/16)
  // = 1/8 = its expected score s(p, o2) (o2 is also its previous frame): nss 1, one entry.
  EXPECT_EQ(detector.Process(Frame({B, C, E}), 10.0).status, DetectionStatus::kNoTemporalConsistency);
  const DetectionResult r = detector.Process(Frame({A, A, B, C}), 11.0);
  EXPECT_EQ(r.status, DetectionStatus::kLowScores);
  EXPECT_EQ(r.candidate, 1);  // the best raw score, o2
  EXPECT_NEAR(r.score, 3.0 / 16.0, kExact);
  EXPECT_NEAR(r.expected_score, 3.0 / 4.0, kExact);
  EXPECT_NEAR(r.nss, 1.0 / 4.0, kExact);
  EXPECT_EQ(r.match, -1);
  EXPECT_EQ(r.island_first, -1);
  EXPECT_EQ(r.island_last, -1);
  EXPECT_EQ(r.consistent_entries, 0);
}

// islands.min_matches_per_group = 3 (with DLoopDetector's 1 every match makes an island); an
// island's length is the frames it spans, last - first + 1, not its number of matches. Old
// frames 0..9 (t = 0..9 s) see one word each, S_i = i (bag {S_i: 1}); idf 1 throughout.
TEST_F(DecisionChain, NoIsland) {
  LoopDetectorOptions options;
  options.islands.min_matches_per_group = 3;
  LoopDetector detector(TinyVocabulary(), options);
  for (WordId i = 0; i < 10; ++i) detector.Process(Frame({i}), i);
  // Frame 10 = {S2, S6} (t = 100): its previous frame, 9, shares nothing (expected score 0).
  EXPECT_EQ(detector.Process(Frame({2, 6}), 100.0).status, DetectionStatus::kLowExpectedScore);
  // Frame 11 = {S2: 1/2, S6: 1/2} (t = 100.1): expected score 1 (identical previous frame);
  // s(11, 2) = s(11, 6) = 1 - 1/2 (1/2 + 1/2) = 1/2, nss 1/2 >= 0.3. Frames 2 and 6 are 4 >= 3
  // (max_intragroup_gap) apart: two islands, each spanning 1 frame < 3, both dropped.
  const DetectionResult r11 = detector.Process(Frame({2, 6}), 100.1);
  EXPECT_EQ(r11.status, DetectionStatus::kNoIsland);
  EXPECT_EQ(r11.candidate, 2);  // equal scores: the lower frame first
  EXPECT_NEAR(r11.score, 0.5, kExact);
  EXPECT_NEAR(r11.expected_score, 1.0, kExact);
  EXPECT_NEAR(r11.nss, 0.5, kExact);
  EXPECT_EQ(r11.island_first, -1);
  EXPECT_EQ(r11.island_last, -1);
  EXPECT_EQ(r11.consistent_entries, 0);
  EXPECT_EQ(r11.match, -1);
  // Frame 12 = {S2, S4}: frames 2 and 4 are 2 < 3 apart, one island [2, 4]: only two matches,
  // but it spans 3 frames >= 3, and is kept. Expected score s(12, 11) =
  // 1 - 1/2 (0 + 1/2 + 1/2) = 1/2, s(12, 2) = s(12, 4) = 1/2: nss 1; first window entry.
  const DetectionResult r12 = detector.Process(Frame({2, 4}), 100.2);
  EXPECT_EQ(r12.status, DetectionStatus::kNoTemporalConsistency);
  EXPECT_EQ(r12.island_first, 2);
  EXPECT_EQ(r12.island_last, 4);
  EXPECT_NEAR(r12.island_score, 2.0, kExact);  // 1 + 1 (normalised scores)
  EXPECT_EQ(r12.candidate, 2);
  EXPECT_NEAR(r12.nss, 1.0, kExact);
  EXPECT_EQ(r12.consistent_entries, 1);
}

// The temporal window, frame by frame, with DLoopDetector's rule (k = 3,
// max_distance_between_groups = 3, max_distance_between_queries = 2): an island is consistent
// with the previous query's best island when they overlap or lie at most 3 frames apart, and the
// previous query that had an island was at most 2 frames before; then entries + 1, else 1.
// Queries without an island leave the window as it was. Old frames 0..29 (t = 0..29 s) see one
// word each, S_i = i; the revisit frames (from 30 on, t = 100 s + 0.1 s a frame) also see Q, a
// word no old frame has, so that consecutive revisit frames always share a word. idf 1.
TEST_F(DecisionChain, NoTemporalConsistency) {
  constexpr WordId Q = 63;
  LoopDetector detector(TinyVocabulary(), LoopDetectorOptions{});
  for (WordId i = 0; i < 30; ++i) detector.Process(Frame({i}), i);
  constexpr auto kNoDb = DetectionStatus::kNoDatabaseResults;
  constexpr auto kNoTc = DetectionStatus::kNoTemporalConsistency;
  struct Row {
    std::vector<WordId> words;
    DetectionStatus status;
    std::int64_t island_first, island_last;
    int entries;
  };
  // nss of every match below: {Q, S_i} = {1/2, 1/2} scores 1/2 against old frame i and 1/2
  // against a previous frame {Q, S_j} or {Q} (the Q term): nss 1; other rows as noted.
  const std::vector<Row> rows = {
      {{Q}, kNoDb, -1, -1, 0},           // 30: Q is in no old frame
      {{Q, 10}, kNoTc, 10, 10, 1},       // 31: first island ever
      {{Q, 11}, kNoTc, 11, 11, 2},       // 32: 11 - 10 = 1 <= 3
      {{Q, 14}, kNoTc, 14, 14, 3},       // 33: 14 - 11 = 3 <= 3 (the bound itself)
      {{Q, 18}, kNoTc, 18, 18, 1},       // 34: 18 - 14 = 4 > 3: restart
      {{Q}, kNoDb, -1, -1, 0},           // 35: no island, window kept
      {{Q, 19}, kNoTc, 19, 19, 2},       // 36: query 36 - 34 = 2 <= 2, 19 - 18 = 1
      {{Q}, kNoDb, -1, -1, 0},           // 37
      {{Q}, kNoDb, -1, -1, 0},           // 38
      {{Q, 20}, kNoTc, 20, 20, 1},       // 39: query 39 - 36 = 3 > 2: restart (island adjacent)
      // 40: {Q, S21, S22} = 1/3 each, 21 and 22 join (1 < max_intragroup_gap 3); expected
      // s(40, 39) = 1/3 (the Q term), scores 1/3: nss 1. 21 - 20 = 1.
      {{Q, 21, 22}, kNoTc, 21, 22, 2},
      // 41: five words, 1/5 each; expected 3 x 1/5 = 3/5 (Q, S21, S22), scores 1/5: nss 1/3 >=
      // 0.3. Island [20, 23] contains [21, 22]: overlap.
      {{Q, 20, 21, 22, 23}, kNoTc, 20, 23, 3},
      // 42: expected s(42, 41) = 1/5 (Q), s(42, 5) = 1/2: nss 5/2. 20 - 5 = 15 > 3: restart.
      {{Q, 5}, kNoTc, 5, 5, 1},
      // 43: {Q: 1/4, S6: 1/4, S26: 1/2}, expected s(43, 42) = 1/4 (Q); s(43, 6) = 1/4 (nss 1),
      // s(43, 26) = 1/2 (nss 2). Two islands, [6, 6] (score 1) and [26, 26] (score 2): the window
      // takes the best, [26, 26], 26 - 5 = 21 > 3: restart, although [6, 6] would have fit.
      {{Q, 6, 26, 26}, kNoTc, 26, 26, 1},
      // 44: {Q: 1/2, S25: 1/2}, expected 1/4, s(44, 25) = 1/2: nss 2; 26 - 25 = 1.
      {{Q, 25}, kNoTc, 25, 25, 2},
  };
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const DetectionResult r = detector.Process(Frame(rows[i].words), 100.0 + 0.1 * static_cast<double>(i));
    SCOPED_TRACE(testing::Message() << "frame " << r.query);
    EXPECT_EQ(r.query, 30 + i);
    EXPECT_EQ(r.status, rows[i].status);
    EXPECT_EQ(r.island_first, rows[i].island_first);
    EXPECT_EQ(r.island_last, rows[i].island_last);
    EXPECT_EQ(r.consistent_entries, rows[i].entries);
    EXPECT_LE(r.consistent_entries, LoopDetectorOptions{}.k);
    EXPECT_EQ(r.candidate, rows[i].island_first);  // every island's best frame is its first
    EXPECT_EQ(r.match, -1);
    EXPECT_EQ(r.candidates_verified, 0);
  }
}

// --- the street: frames that reach verification ----------------------------------------------
// Old frames 0..9 (t = 0..9 s): frame i sees 12 landmarks of its own, all of the word
// StreetWord(i), at random 3D points in front of it (coordinates in its camera frame). StreetWord(i) =
// 16 (i mod 4) + i / 4 puts consecutive old frames under different level-1 nodes, so
// verification never compares features of two old frames (see the vocabulary above). The revisit
// (frames 10..14, t = 100.0..100.4 s) passes old frames 3..7 with the camera moved by the same
// pose each time, X_revisit = R X_old + t (R: 3 degrees of yaw, t = (-1, 0, -0.5) m): frame
// 10 + j sees all 12 landmarks of old frame 3 + j and the first 4 of old frame 4 + j.
// Pinhole camera fx = fy = 500, (cx, cy) = (320, 240); keypoints are exact projections.
constexpr int kLandmarks = 12;  // = verification.min_inliers
constexpr int kSeenOfNext = 4;
constexpr double kF = 500.0, kCx = 320.0, kCy = 240.0;

WordId StreetWord(int old_frame) { return static_cast<WordId>(16 * (old_frame % 4) + old_frame / 4); }

Eigen::Matrix3d RevisitRotation() {
  return Eigen::AngleAxisd(3.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Vector3d RevisitTranslation() { return Eigen::Vector3d(-1.0, 0.0, -0.5); }

Keypoint Project(const Eigen::Vector3d& x) {
  Keypoint k;
  k.x = static_cast<float>(kF * x.x() / x.z() + kCx);
  k.y = static_cast<float>(kF * x.y() / x.z() + kCy);
  k.size = 31.f;
  return k;
}

struct Scene {
  std::vector<std::vector<Eigen::Vector3d>> points;  // per old frame, per landmark
};

Scene MakeStreet() {
  internal::Random rng(7);
  Scene s;
  for (int i = 0; i < 10; ++i) {
    s.points.emplace_back();
    for (int n = 0; n < kLandmarks; ++n)
      s.points.back().emplace_back(-2.5 + 5.0 * rng.Uniform(), -2.0 + 4.0 * rng.Uniform(), 8.0 + 8.0 * rng.Uniform());
  }
  return s;
}

std::uint64_t LandmarkId(int old_frame, int n) { return static_cast<std::uint64_t>(100 * old_frame + n + 1); }

Features OldFrame(const Scene& s, int i) {
  Features f;
  f.image_width = 640;
  f.image_height = 480;
  for (int n = 0; n < kLandmarks; ++n) {
    f.keypoints.push_back(Project(s.points[static_cast<std::size_t>(i)][static_cast<std::size_t>(n)]));
    f.descriptors.push_back(WordDescriptor(StreetWord(i), LandmarkId(i, n)));
  }
  return f;
}

Features RevisitFrame(const Scene& s, int j) {
  Features f;
  f.image_width = 640;
  f.image_height = 480;
  auto see = [&](int old_frame, int count) {
    for (int n = 0; n < count; ++n) {
      const Eigen::Vector3d& x = s.points[static_cast<std::size_t>(old_frame)][static_cast<std::size_t>(n)];
      f.keypoints.push_back(Project(RevisitRotation() * x + RevisitTranslation()));
      f.descriptors.push_back(WordDescriptor(StreetWord(old_frame), LandmarkId(old_frame, n)));
    }
  };
  see(3 + j, kLandmarks);
  see(4 + j, kSeenOfNext);
  return f;
}

// Where old frame 7's keypoints are: the projections of its landmarks, or uniform random pixels.
enum class Frame7Keypoints { kProjected, kRandom };

// Runs the street and returns the results of the revisit frames 10..14.
std::vector<DetectionResult> DriveStreet(LoopDetector* detector, Frame7Keypoints frame_7) {
  const Scene street = MakeStreet();
  internal::Random rng(11);
  for (int i = 0; i < 10; ++i) {
    Features f = OldFrame(street, i);
    if (i == 7 && frame_7 == Frame7Keypoints::kRandom) {
      for (Keypoint& k : f.keypoints) {
        k.x = static_cast<float>(640.0 * rng.Uniform());
        k.y = static_cast<float>(480.0 * rng.Uniform());
      }
    }
    detector->Process(std::move(f), i);
  }
  std::vector<DetectionResult> revisit;
  for (int j = 0; j < 5; ++j) revisit.push_back(detector->Process(RevisitFrame(street, j), 100.0 + 0.1 * j));
  return revisit;
}

// Bags (idf 1): old frame i = {StreetWord(i): 1}; revisit frame 10 + j = 12 x StreetWord(3 + j)
// and 4 x StreetWord(4 + j) = {3/4, 1/4}. Frame 10's previous frame is old frame 9, which shares no word:
// expected score 0. From frame 11 on, the expected score is the shared word's 1/4 (min(3/4, 1/4)),
// the scores are 3/4 against old 3 + j (nss 3) and 1/4 against old 4 + j (nss 1), and the island
// is [3 + j, 4 + j] (adjacent), best frame 3 + j; consecutive islands overlap, so the entries are
// 1, 2, 3, 4 for frames 11..14, and frame 14 (4 > k = 3) verifies old frame 7.
void ExpectTheRevisitUpToVerification(const std::vector<DetectionResult>& revisit) {
  ASSERT_EQ(revisit.size(), 5u);
  EXPECT_EQ(revisit[0].status, DetectionStatus::kLowExpectedScore);
  EXPECT_EQ(revisit[0].candidate, 3);
  EXPECT_NEAR(revisit[0].score, 0.75, kExact);
  EXPECT_EQ(revisit[0].expected_score, 0.0);
  for (int j = 1; j <= 4; ++j) {
    const DetectionResult& r = revisit[static_cast<std::size_t>(j)];
    SCOPED_TRACE(testing::Message() << "frame " << r.query);
    if (j < 4) {
      EXPECT_EQ(r.status, DetectionStatus::kNoTemporalConsistency);
    }
    EXPECT_EQ(r.island_first, 3 + j);
    EXPECT_EQ(r.island_last, 4 + j);
    EXPECT_NEAR(r.island_score, 4.0, kExact);  // nss 3 + 1
    EXPECT_EQ(r.candidate, 3 + j);
    EXPECT_NEAR(r.score, 0.75, kExact);
    EXPECT_NEAR(r.expected_score, 0.25, kExact);
    EXPECT_NEAR(r.nss, 3.0, kExact);
    EXPECT_EQ(r.consistent_entries, j);
    EXPECT_EQ(r.candidates_verified, j < 4 ? 0 : 1);
  }
}

// Frame 14 against old frame 7, with the direct index at level 1: the 12 features of
// StreetWord(7) (level-1 node 3) meet old frame 7's 12 features, each its own landmark at
// distance 0 and the others at >= 1 bit (the landmark ids differ), so every one passes the ratio
// test (0 <= 0.6 x second); the 4 of StreetWord(8) (level-1 node 0) meet nothing. 12 matches, and
// they are exact projections of one rigid scene, so the true fundamental matrix has all 12 as
// inliers: exactly verification.min_inliers, which is enough (DLoopDetector: >= min_Fpoints).
TEST_F(DecisionChain, Loop) {
  LoopDetector detector(TinyVocabulary(), LoopDetectorOptions{});
  const std::vector<DetectionResult> revisit = DriveStreet(&detector, Frame7Keypoints::kProjected);
  ExpectTheRevisitUpToVerification(revisit);
  const DetectionResult& r = revisit[4];
  EXPECT_EQ(r.status, DetectionStatus::kLoop);
  EXPECT_EQ(r.match, 7);
  EXPECT_EQ(r.candidate, 7);
  EXPECT_EQ(r.island_first, 7);
  EXPECT_EQ(r.island_last, 8);
  EXPECT_EQ(r.consistent_entries, 4);
  EXPECT_TRUE(r.verification.verified);
  EXPECT_EQ(r.verification.status, VerificationStatus::kOk);
  EXPECT_EQ(r.verification.num_matches, kLandmarks);
  EXPECT_EQ(r.verification.num_inliers, kLandmarks);
  for (const FeatureMatch& m : r.verification.inliers) {
    EXPECT_EQ(m.query_index, m.match_index);  // landmark n of old frame 7 is feature n of both
    EXPECT_EQ(m.hamming, 0);
  }
  // The estimated F is the true one up to scale and sign: x_old^T F x_revisit = 0 with
  // X_old = R^T X_revisit - R^T t, so F = K^-T [-R^T t]x R^T K^-1 (unit Frobenius norm). Keypoints
  // are floats (~3e-5 px at 600 px), hence the tolerance.
  Eigen::Matrix3d K;
  K << kF, 0, kCx, 0, kF, kCy, 0, 0, 1;
  const Eigen::Matrix3d Rt = RevisitRotation().transpose();
  const Eigen::Vector3d t = -Rt * RevisitTranslation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Eigen::Matrix3d F = K.inverse().transpose() * tx * Rt * K.inverse();
  F.normalize();
  const Eigen::Matrix3d& estimated = r.verification.fundamental;
  EXPECT_LT(std::min((estimated - F).norm(), (estimated + F).norm()), 1e-3) << estimated << "\n\n" << F;
  ASSERT_EQ(detector.loops().size(), 1u);
  EXPECT_EQ(detector.loops()[0].query, 14u);
  EXPECT_EQ(detector.stats().loops, 1u);
}

// The same street with old frame 7's keypoints at random pixels (seeded): the words, the islands,
// the window and the 12 descriptor matches are those of the Loop test, but the correspondences
// are unrelated points. A fundamental matrix (7 degrees of freedom) fits any 7 of them exactly;
// all 12 would have to lie within 2 px of its epipolar lines. (Over placements with seeds
// 0..999, RANSAC found 7 to 10 inliers.)
TEST_F(DecisionChain, FailedGeometry) {
  LoopDetector detector(TinyVocabulary(), LoopDetectorOptions{});
  const std::vector<DetectionResult> revisit = DriveStreet(&detector, Frame7Keypoints::kRandom);
  ExpectTheRevisitUpToVerification(revisit);
  const DetectionResult& r = revisit[4];
  EXPECT_EQ(r.status, DetectionStatus::kFailedGeometry);
  EXPECT_EQ(r.match, -1);
  EXPECT_EQ(r.candidate, 7);
  EXPECT_EQ(r.island_first, 7);
  EXPECT_EQ(r.island_last, 8);
  EXPECT_EQ(r.consistent_entries, 4);
  EXPECT_FALSE(r.verification.verified);
  EXPECT_EQ(r.verification.status, VerificationStatus::kTooFewInliers);
  EXPECT_EQ(r.verification.num_matches, kLandmarks);
  EXPECT_LT(r.verification.num_inliers, LoopDetectorOptions{}.verification.min_inliers);
  EXPECT_TRUE(detector.loops().empty());
}

}  // namespace
}  // namespace loopdetect
