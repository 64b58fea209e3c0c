// The online detector with descriptors other than 256-bit ORB: the direct index of a
// DescriptorVocabulary, matching by Hamming of any width and by L2, the kind-aware vocabulary
// tree index, checkpoints, and SIFT loops on the demo sequence against its ground truth.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loopdetect/config.h"
#include "loopdetect/core/random.h"
#include "loopdetect/descriptor_set.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/errors.h"
#include "loopdetect/geometric_verification.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/hashbow_index.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "loopdetect/pose_error.h"
#include "loopdetect/scoring.h"
#include "loopdetect/verification/matching.h"
#include "loopdetect/vocabulary_tree_index.h"
#include "test/demo_sequence.h"

namespace loopdetect {
namespace {

// Rows around `modes` random centres (floats in [0, 1) with noise 0.02, or binary with 3 % of the
// bits flipped), one DescriptorSet per image.
std::vector<DescriptorSet> ClusteredSets(DescriptorKind kind, int width, int images, int rows, int modes, std::uint64_t seed) {
  internal::Random rng(seed);
  const bool binary = IsBinary(kind);
  const int row_bytes = (width + 7) / 8;
  std::vector<std::vector<float>> float_modes(modes, std::vector<float>(width));
  std::vector<std::vector<std::uint8_t>> binary_modes(modes, std::vector<std::uint8_t>(row_bytes));
  for (int m = 0; m < modes; ++m) {
    for (float& v : float_modes[m]) v = static_cast<float>(rng.Uniform());
    for (int b = 0; b < width; ++b)
      if (rng.Uniform() < 0.5) binary_modes[m][b / 8] |= static_cast<std::uint8_t>(1u << (b % 8));
  }
  std::vector<DescriptorSet> sets(images);
  for (DescriptorSet& s : sets) {
    s.kind = kind;
    s.width = width;
    for (int r = 0; r < rows; ++r) {
      const int m = static_cast<int>(rng.Below(static_cast<std::uint64_t>(modes)));
      if (binary) {
        std::vector<std::uint8_t> row = binary_modes[m];
        for (int b = 0; b < width; ++b)
          if (rng.Uniform() < 0.03) row[b / 8] ^= static_cast<std::uint8_t>(1u << (b % 8));
        s.bytes.insert(s.bytes.end(), row.begin(), row.end());
      } else {
        for (int d = 0; d < width; ++d) s.floats.push_back(float_modes[m][d] + static_cast<float>(0.02 * (rng.Uniform() - 0.5)));
      }
      s.keypoints.push_back({static_cast<float>(r), static_cast<float>(r % 7), 7.f, 0.f, 1.f, 0});
    }
  }
  return sets;
}

// Rows grouped by the direct index: row -> group position.
std::vector<int> GroupOfRow(const FeatureVector& fv, std::size_t rows) {
  std::vector<int> group(rows, -1);
  for (std::size_t n = 0; n < fv.nodes.size(); ++n)
    for (const std::uint32_t* f = fv.begin_of(n); f != fv.end_of(n); ++f) group[*f] = static_cast<int>(n);
  return group;
}

class DirectIndexOfKind : public ::testing::TestWithParam<std::pair<DescriptorKind, int>> {};

// Oracle: Quantize (the greedy descent, tested on its own) for the words; a node one level up must
// hold whole leaves (a coarsening of the word partition) and the groups nest level by level.
TEST_P(DirectIndexOfKind, GroupsAreTheWordsAndTheirAncestors) {
  const auto [kind, width] = GetParam();
  const std::vector<DescriptorSet> sets = ClusteredSets(kind, width, 20, 60, 40, 3);
  DescriptorVocabularyOptions o;
  o.branching = 4;
  o.levels = 3;
  const DescriptorVocabulary vocabulary = DescriptorVocabulary::Train(sets, o);
  const Features f = ToFeatures(sets[5]);
  std::vector<std::vector<int>> groups;
  for (int up = 0; up < 3; ++up) {
    BowVector bow;
    FeatureVector fv;
    vocabulary.Transform(f, up, &bow, &fv);
    EXPECT_EQ(bow, vocabulary.Transform(sets[5])) << "levels up " << up;
    groups.push_back(GroupOfRow(fv, f.size()));
  }
  auto word = [&](std::size_t row) { return IsBinary(kind) ? vocabulary.Quantize(f.binary_row(row)) : vocabulary.Quantize(f.float_row(row)); };
  // A row is left out exactly when its word has IDF 0 (it is in every training image).
  int left_out = 0;
  for (std::size_t a = 0; a < f.size(); ++a) {
    EXPECT_EQ(groups[0][a] < 0, vocabulary.idf(word(a)) <= 0.0) << a;
    left_out += groups[0][a] < 0;
  }
  EXPECT_LT(left_out, static_cast<int>(f.size()) / 2);
  // Level 0: same word <=> same group.
  for (std::size_t a = 0; a < f.size(); ++a)
    for (std::size_t b = 0; b < f.size(); ++b) {
      if (groups[0][a] < 0 || groups[0][b] < 0) continue;
      EXPECT_EQ(word(a) == word(b), groups[0][a] == groups[0][b]) << a << " " << b;
      for (int up = 1; up < 3; ++up)
        if (groups[up - 1][a] == groups[up - 1][b]) {
          EXPECT_EQ(groups[up][a], groups[up][b]) << "level " << up;
        }
    }
  // Two levels up on a 3-level tree of branching 4: at most 4 groups (the root's children).
  std::set<int> top(groups[2].begin(), groups[2].end());
  top.erase(-1);
  EXPECT_LE(top.size(), 4u);
  EXPECT_GE(top.size(), 2u);
  BowVector bow;
  FeatureVector fv;
  EXPECT_THROW(vocabulary.Transform(f, 3, &bow, &fv), InvalidArgumentError);
}

INSTANTIATE_TEST_SUITE_P(Kinds, DirectIndexOfKind,
                         ::testing::Values(std::make_pair(DescriptorKind::kBrisk, 512), std::make_pair(DescriptorKind::kAkaze, 486),
                                           std::make_pair(DescriptorKind::kSift, 128), std::make_pair(DescriptorKind::kLearned, 64)));

Features FloatFeatures(const std::vector<std::vector<float>>& rows) {
  Features f;
  f.kind = DescriptorKind::kSift;
  f.width = static_cast<int>(rows.front().size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    f.floats.insert(f.floats.end(), rows[i].begin(), rows[i].end());
    f.keypoints.push_back({static_cast<float>(i), 0.f, 7.f, 0.f, 1.f, 0});
  }
  return f;
}

TEST(FeatureKindMatching, FloatRatioTestOnL2Distances) {
  // Query rows q0 = (0, 0), q1 = (10, 0), q2 = (5, 5); match rows m0 = (10, 1) (q1 at 1), m1 =
  // (0, 2) (q0 at 2), m2 = (5, 9), m3 = (6, 9): q2's two nearest are m2 at 4 and m3 at sqrt(17)
  // = 4.12: ratio 0.97 > 0.8, rejected. q0: m1 at 2, next m2 at sqrt(41) = 6.4: 0.31, kept; q1:
  // m0 at 1, next m3 at sqrt(97): kept.
  const Features q = FloatFeatures({{0, 0}, {10, 0}, {5, 5}});
  const Features m = FloatFeatures({{10, 1}, {0, 2}, {5, 9}, {6, 9}});
  GeometricVerificationOptions o;
  o.method = MatchingMethod::kExhaustive;
  o.ratio = 0.8;
  const std::vector<FeatureMatch> matches = internal::MatchFeatures(o, q, {}, m, {});
  ASSERT_EQ(matches.size(), 2u);
  EXPECT_EQ(matches[0].query_index, 0);
  EXPECT_EQ(matches[0].match_index, 1);
  EXPECT_FLOAT_EQ(matches[0].l2, 2.f);
  EXPECT_EQ(matches[0].hamming, 0);
  EXPECT_EQ(matches[1].query_index, 1);
  EXPECT_EQ(matches[1].match_index, 0);
  EXPECT_FLOAT_EQ(matches[1].l2, 1.f);
  o.ratio = 0.98;  // now q2 -> m2 passes too
  EXPECT_EQ(internal::MatchFeatures(o, q, {}, m, {}).size(), 3u);
}

Features BinaryFeatures(DescriptorKind kind, int width, const std::vector<std::vector<std::uint8_t>>& rows) {
  Features f;
  f.kind = kind;
  f.width = width;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    f.binary.insert(f.binary.end(), rows[i].begin(), rows[i].end());
    f.keypoints.push_back({static_cast<float>(i), 0.f, 7.f, 0.f, 1.f, 0});
  }
  return f;
}

// A 64-byte row with the first `bits` bits set.
std::vector<std::uint8_t> FirstBits(int bits) {
  std::vector<std::uint8_t> row(64, 0);
  for (int b = 0; b < bits; ++b) row[b / 8] |= static_cast<std::uint8_t>(1u << (b % 8));
  return row;
}

TEST(FeatureKindMatching, BriskThresholdIsMaxHammingScaledToItsWidth) {
  // max_hamming 50 of 256 bits is 100 of BRISK's 512: a single candidate at 100 bits matches, at
  // 101 it does not.
  GeometricVerificationOptions o;
  o.method = MatchingMethod::kExhaustive;
  EXPECT_EQ(internal::ScaledMaxHamming(50, 512), 100);
  EXPECT_EQ(internal::ScaledMaxHamming(50, 486), 95);
  const Features q = BinaryFeatures(DescriptorKind::kBrisk, 512, {FirstBits(0)});
  EXPECT_EQ(internal::MatchFeatures(o, q, {}, BinaryFeatures(DescriptorKind::kBrisk, 512, {FirstBits(100)}), {}).size(), 1u);
  EXPECT_TRUE(internal::MatchFeatures(o, q, {}, BinaryFeatures(DescriptorKind::kBrisk, 512, {FirstBits(101)}), {}).empty());
  const auto m = internal::MatchFeatures(o, q, {}, BinaryFeatures(DescriptorKind::kBrisk, 512, {FirstBits(100)}), {});
  EXPECT_EQ(m[0].hamming, 100);
}

TEST(FeatureKindMatching, KindsThatDifferAreRefusedNamingBoth) {
  GeometricVerificationOptions o;
  o.method = MatchingMethod::kExhaustive;
  const Features brisk = BinaryFeatures(DescriptorKind::kBrisk, 512, {FirstBits(3)});
  const Features sift = FloatFeatures({{1, 2}});
  try {
    internal::MatchFeatures(o, brisk, {}, sift, {});
    FAIL() << "no error";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("brisk (512-bit binary)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sift (2 float)"), std::string::npos) << e.what();
  }
  Features bad = sift;
  bad.floats.pop_back();  // half a row
  EXPECT_THROW(internal::ValidateFeatures(bad, "query"), InvalidArgumentError);
}

TEST(DescriptorTreeIndex, QueryRanksLikeBruteForceScoring) {
  const std::vector<DescriptorSet> sets = ClusteredSets(DescriptorKind::kLearned, 32, 60, 50, 30, 9);
  DescriptorVocabularyOptions o;
  o.branching = 5;
  o.levels = 3;
  auto vocabulary = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Train(sets, o));
  DescriptorTreeIndex index(vocabulary, 1);
  std::vector<IndexedFrame> frames;
  for (const DescriptorSet& s : sets) {
    frames.push_back(index.DescribeFeatures(ToFeatures(s)));
    index.Add(frames.back());
  }
  for (int q : {0, 17, 59}) {
    const auto results = index.Query(frames[q], 10, 40);
    std::vector<QueryResult> brute;
    for (FrameId f = 0; f <= 40; ++f) {
      const double s = Score(vocabulary->scoring(), frames[q].bow, frames[f].bow);
      if (s > 0) brute.push_back({f, s});
    }
    std::stable_sort(brute.begin(), brute.end(), [](const QueryResult& a, const QueryResult& b) { return a.score > b.score; });
    brute.resize(std::min<std::size_t>(brute.size(), 10));
    ASSERT_EQ(results.size(), brute.size());
    for (std::size_t i = 0; i < brute.size(); ++i) {
      EXPECT_EQ(results[i].frame, brute[i].frame);
      EXPECT_NEAR(results[i].score, brute[i].score, 1e-12);
    }
    EXPECT_NEAR(index.ScoreAdded(frames[q], 3), Score(vocabulary->scoring(), frames[q].bow, frames[3].bow), 1e-12);
  }
  // ORB descriptors, or another kind, are refused naming both.
  try {
    index.Describe({Descriptor256{}});
    FAIL() << "no error";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("learned (32 float)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("orb"), std::string::npos) << e.what();
  }
  // An index of ORB descriptors refuses these features with the method's name.
  const std::unique_ptr<PlaceIndex> hashbow = MakeHashBowIndex(HashBowOptions{});
  try {
    hashbow->DescribeFeatures(ToFeatures(sets[0]));
    FAIL() << "no error";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("hashbow"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("learned (32 float)"), std::string::npos) << e.what();
  }
}

TEST(FeatureKinds, SetToFeaturesAndBackKeepEveryRow) {
  for (const auto& [kind, width] : {std::make_pair(DescriptorKind::kAkaze, 486), std::make_pair(DescriptorKind::kSift, 128)}) {
    const DescriptorSet s = ClusteredSets(kind, width, 1, 9, 3, 1)[0];
    const Features f = ToFeatures(s);
    EXPECT_EQ(f.size(), 9u);
    EXPECT_TRUE(f.descriptors.empty());
    const DescriptorSet back = ToDescriptorSet(f);
    EXPECT_EQ(back.bytes, s.bytes);
    EXPECT_EQ(back.floats, s.floats);
    EXPECT_EQ(back.kind, kind);
  }
  DescriptorSet bad = ClusteredSets(DescriptorKind::kBrisk, 512, 1, 4, 2, 1)[0];
  bad.keypoints.pop_back();
  EXPECT_THROW(ToFeatures(bad), InvalidArgumentError);
}

// SIFT along the demo sequence (413 frames, 61 with a true loop), vocabulary trained on every 3rd
// frame, the demo's detector settings: every loop is checked against the poses.
struct SiftDemo {
  std::vector<Features> features;
  std::shared_ptr<const DescriptorVocabulary> vocabulary;
};

const SiftDemo& Sift() {
  static const SiftDemo demo = [] {
    SiftDemo d;
    DescriptorExtractorOptions o;
    o.type = FeatureType::kSift;
    o.num_features = 500;
    const DescriptorExtractor extractor(o);
    std::vector<DescriptorSet> training;
    for (std::size_t i = 0; i < test::Demo().dataset.size(); ++i) {
      DescriptorSet s = extractor.Extract(test::Demo().dataset.LoadImage(i));
      if (i % 3 == 0) training.push_back(s);
      d.features.push_back(ToFeatures(std::move(s)));
    }
    DescriptorVocabularyOptions vo;
    vo.branching = 10;
    vo.levels = 4;
    d.vocabulary = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Train(training, vo));
    return d;
  }();
  return demo;
}

LoopDetectorOptions DemoDetectorOptions() {
  return LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml").detector;
}

TEST(FeatureKindsDetector, SiftLoopsOnTheDemoAreTrueLoops) {
  LoopDetectorOptions options = DemoDetectorOptions();
  options.direct_index_levels_up = 2;
  LoopDetector detector(std::make_unique<DescriptorTreeIndex>(Sift().vocabulary, options.direct_index_levels_up), options, {},
                        test::Demo().dataset.intrinsics());
  std::vector<std::pair<int, int>> loops;
  int with_pose = 0, rotation_within_3deg = 0;
  for (std::size_t i = 0; i < Sift().features.size(); ++i) {
    const DetectionResult r = detector.Process(Sift().features[i], test::Demo().dataset.frame(i).timestamp_s);
    if (r.status != DetectionStatus::kLoop) continue;
    loops.emplace_back(static_cast<int>(r.query), static_cast<int>(r.match));
    EXPECT_GE(r.verification.num_inliers, options.verification.min_inliers);
    if (r.verification.has_pose) {
      ++with_pose;
      // Against the ground-truth poses (LoopPoseError, tested on its own).
      LoopRelativePose loop{static_cast<int>(r.query), static_cast<int>(r.match), true, r.verification.rotation, r.verification.translation};
      const auto error = LoopPoseError(loop, test::Demo().dataset.frame(r.query), test::Demo().dataset.frame(static_cast<std::size_t>(r.match)));
      ASSERT_TRUE(error.has_value());
      if (error->rotation_deg < 3.0) ++rotation_within_3deg;
    }
  }
  const GroundTruth gt = GroundTruth::FromPositions(test::Demo().dataset.frames(), GroundTruthOptions{});
  const DetectionMetrics m = Evaluate(loops, static_cast<int>(Sift().features.size()), gt);
  // Every loop the metrics count (the frames >= min_gap_s apart; nearer ones are ignored by the
  // contract: the road ahead) is at the right place: no false loop beyond the next-lane band (6 m).
  for (const auto& [q, match] : loops) {
    if (test::Demo().dataset.frame(q).timestamp_s - test::Demo().dataset.frame(match).timestamp_s >= GroundTruthOptions{}.min_gap_s) {
      EXPECT_LT((test::Demo().dataset.frame(q).position - test::Demo().dataset.frame(match).position).norm(), 6.0) << q << " -> " << match;
    }
  }
  EXPECT_GE(m.tp, 15) << "recall " << m.recall;
  EXPECT_GE(with_pose, m.tp / 2);
  EXPECT_GE(rotation_within_3deg, with_pose * 8 / 10);
}

TEST(FeatureKindsDetector, CheckpointOfSiftFeaturesResumesIdentically) {
  LoopDetectorOptions options = DemoDetectorOptions();
  auto make = [&] { return std::make_unique<DescriptorTreeIndex>(Sift().vocabulary, options.direct_index_levels_up); };
  const std::size_t n = 260, cut = 130;
  LoopDetector straight(make(), options, {}, test::Demo().dataset.intrinsics());
  std::vector<DetectionResult> reference;
  for (std::size_t i = 0; i < n; ++i) reference.push_back(straight.Process(Sift().features[i], test::Demo().dataset.frame(i).timestamp_s));
  const std::string dir = ::testing::TempDir() + "/feature_kinds_ckpt";
  std::filesystem::create_directories(dir);
  for (const bool store : {true, false}) {
    LoopDetector first(make(), options, {}, test::Demo().dataset.intrinsics());
    for (std::size_t i = 0; i < cut; ++i) first.Process(Sift().features[i], test::Demo().dataset.frame(i).timestamp_s);
    const std::string path = dir + "/sift.ldck";
    first.Save(path, CheckpointOptions{store});
    const FeatureSource source = [&](FrameId f) { return Sift().features[f]; };
    LoopDetector resumed = LoopDetector::Load(path, make(), options, {}, test::Demo().dataset.intrinsics(), source);
    int loops = 0;
    for (std::size_t i = cut; i < n; ++i) {
      const DetectionResult r = resumed.Process(Sift().features[i], test::Demo().dataset.frame(i).timestamp_s);
      EXPECT_EQ(r.status, reference[i].status) << "frame " << i;
      EXPECT_EQ(r.match, reference[i].match) << "frame " << i;
      EXPECT_EQ(r.score, reference[i].score) << "frame " << i;
      loops += r.status == DetectionStatus::kLoop;
    }
    EXPECT_EQ(resumed.features(5).floats, Sift().features[5].floats);
    if (store) {
      EXPECT_GT(loops + static_cast<int>(first.loops().size()), 0);
    }
    // Into an index over another vocabulary: refused.
    DescriptorVocabularyOptions vo;
    vo.branching = 10;
    vo.levels = 3;
    auto other = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Train({ToDescriptorSet(Sift().features[0])}, vo));
    EXPECT_THROW(LoopDetector::Load(path, std::make_unique<DescriptorTreeIndex>(other, options.direct_index_levels_up), options, {},
                                    test::Demo().dataset.intrinsics(), source),
                 FormatError);
  }
}

TEST(FeatureKindsConfig, OtherTypesNeedTheVocabularyTreeOfTheirKind) {
  EXPECT_THROW(LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml", {"features.type=sift", "index.method=hbst"}),
               ConfigError);
  EXPECT_THROW(LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml", {"features.type=onnx"}), ConfigError);
  const RunConfig sift = LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml", {"features.type=sift"});
  DescriptorVocabularyOptions vo;
  vo.levels = 3;
  const std::vector<DescriptorSet> brisk_sets = ClusteredSets(DescriptorKind::kBrisk, 512, 4, 30, 10, 2);
  auto brisk = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Train(brisk_sets, vo));
  try {
    MakeConfigDescriptorIndex(sift, brisk, "v.ldkv");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("brisk (512-bit binary)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("v.ldkv"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RequireOrbFeatures(sift, "loopdetect sweep"), InvalidArgumentError);
  EXPECT_EQ(ConfigDescriptorOptions(sift).type, FeatureType::kSift);
}

}  // namespace
}  // namespace loopdetect
