// The PlaceIndex contract, checked the same way for every method, and the detector's decision
// chain on each method (islands, temporal consistency and verification are shared): on the shipped
// demo sequence, against the pose-derived ground truth.
#include "loopdetect/place_index.h"

#include <algorithm>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "loopdetect/place_index_options.h"
#include "test/demo_sequence.h"
#include "test/fixture_util.h"
#include "test/test_util.h"

namespace loopdetect {
namespace {

using test::Demo;
using test::DemoSequence;

PlaceIndexOptions OptionsOf(IndexMethod method) {
  PlaceIndexOptions o;
  o.method = method;
  return o;
}

std::unique_ptr<PlaceIndex> MakeIndex(IndexMethod method) {
  return MakePlaceIndex(OptionsOf(method), Demo().vocabulary, 2);
}

class EveryMethod : public ::testing::TestWithParam<IndexMethod> {};

TEST_P(EveryMethod, QueriesKeepTheContractAndFindTheFrameItself) {
  const DemoSequence& demo = Demo();
  std::unique_ptr<PlaceIndex> index = MakeIndex(GetParam());
  const std::size_t n = 150;
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(index->Add(index->Describe(demo.features[i].descriptors)), i);
  EXPECT_EQ(index->size(), n);
  EXPECT_GT(index->num_entries(), 0u);
  EXPECT_GT(index->MemoryBytes(), 0u);
  for (std::size_t q = 5; q < n; q += 7) {
    const IndexedFrame query = index->Describe(demo.features[q].descriptors);
    const std::vector<QueryResult> results = index->Query(query, 10, static_cast<std::int64_t>(n) - 1);
    ASSERT_FALSE(results.empty()) << q;
    EXPECT_LE(results.size(), 10u);
    EXPECT_EQ(results.front().frame, q) << "its own copy first";
    for (std::size_t k = 0; k < results.size(); ++k) {
      EXPECT_GT(results[k].score, 0.0);
      EXPECT_LT(results[k].frame, n);
      // On Query's scale (the tree's stored weights are floats: equal to rounding).
      EXPECT_NEAR(index->ScoreAdded(query, results[k].frame), results[k].score, 1e-6) << q << " " << results[k].frame;
      if (k > 0) {
        const QueryResult& a = results[k - 1];
        const QueryResult& b = results[k];
        EXPECT_TRUE(a.score > b.score || (a.score == b.score && a.frame < b.frame)) << "best first, ties by id";
      }
    }
    // Only frames up to max_frame: the frame itself is gone, the best of the rest remain in order.
    const std::vector<QueryResult> older = index->Query(query, 10, static_cast<std::int64_t>(q) - 1);
    for (const QueryResult& r : older) EXPECT_LT(r.frame, q);
    std::vector<QueryResult> expected;
    for (const QueryResult& r : index->Query(query, static_cast<int>(n), static_cast<std::int64_t>(n) - 1))
      if (r.frame < q) expected.push_back(r);
    expected.resize(std::min<std::size_t>(expected.size(), 10));
    EXPECT_EQ(older, expected) << q;
  }
}

std::vector<DetectionResult> RunDemo(LoopDetector* detector, std::size_t begin, std::size_t end) {
  std::vector<DetectionResult> out;
  for (std::size_t i = begin; i < end; ++i)
    out.push_back(detector->Process(Demo().features[i], Demo().dataset.frame(i).timestamp_s));
  return out;
}

// The demo's shipped settings (config/sample.yaml, chosen for the tree) with each index: loops are
// found, none at a wrong place (farther than 6 m by the poses), at most one a lane beside.
TEST_P(EveryMethod, DetectorOnTheDemoFindsLoopsNoneAtAWrongPlace) {
  const DemoSequence& demo = Demo();
  const RunConfig config = LoadRunConfig(std::string(LOOPDETECT_SOURCE_DIR) + "/config/sample.yaml");
  LoopDetector detector(MakeIndex(GetParam()), config.detector, {}, demo.dataset.intrinsics());
  const auto results = RunDemo(&detector, 0, demo.dataset.size());
  std::vector<std::pair<int, int>> detections;
  for (const DetectionResult& r : results)
    if (r.status == DetectionStatus::kLoop) detections.emplace_back(static_cast<int>(r.query), static_cast<int>(r.match));
  const GroundTruth gt = GroundTruth::FromPositions(demo.dataset.frames(), GroundTruthOptions{});
  const DetectionMetrics m = Evaluate(detections, static_cast<int>(results.size()), gt);
  EXPECT_EQ(m.fp, m.fp_bands.radius_to_6m) << ToString(GetParam());
  EXPECT_LE(m.fp, 1) << ToString(GetParam());
  EXPECT_GE(m.tp, 5) << ToString(GetParam());
  if (GetParam() == IndexMethod::kVocabularyTree) {
    EXPECT_EQ(m.fp, 0);  // as LoopDetector.FindsTheDemoLoops...
  }
}

// Both modes: localise verifies old frames against each other and reuses those verifications
// across queries (not saved in the checkpoint), which must not make a resumed run decide otherwise.
void ExpectResumeGivesTheUninterruptedResults(IndexMethod method, const LoopDetectorOptions& options) {
  const DemoSequence& demo = Demo();
  const std::size_t n = demo.dataset.size(), cut = n / 2 + 7;
  LoopDetector uninterrupted(MakeIndex(method), options, {}, demo.dataset.intrinsics());
  const auto expected = RunDemo(&uninterrupted, 0, n);
  test::TempDir dir;
  LoopDetector first(MakeIndex(method), options, {}, demo.dataset.intrinsics());
  auto results = RunDemo(&first, 0, cut);
  first.Save(dir.file("state.ldck"));
  LoopDetector resumed = LoopDetector::Load(dir.file("state.ldck"), MakeIndex(method), options, {}, demo.dataset.intrinsics());
  EXPECT_EQ(resumed.index().Description(), first.index().Description());
  const auto rest = RunDemo(&resumed, cut, n);
  results.insert(results.end(), rest.begin(), rest.end());
  ASSERT_EQ(results.size(), expected.size());
  int loops = 0;
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(results[i].status, expected[i].status) << i;
    EXPECT_EQ(results[i].match, expected[i].match) << i;
    EXPECT_EQ(results[i].score, expected[i].score) << i;
    EXPECT_EQ(results[i].expected_score, expected[i].expected_score) << i;
    EXPECT_EQ(results[i].verification.inliers, expected[i].verification.inliers) << i;
    loops += expected[i].status == DetectionStatus::kLoop;
  }
  EXPECT_GT(loops, 0);  // the comparison covers decisions that matter
}

TEST_P(EveryMethod, CheckpointAndContinueGivesTheUninterruptedResults) {
  ExpectResumeGivesTheUninterruptedResults(GetParam(), LoopDetectorOptions{});
  LoopDetectorOptions localise;
  localise.mode = DetectorMode::kLocalise;
  localise.k = 0;
  ExpectResumeGivesTheUninterruptedResults(GetParam(), localise);
}

INSTANTIATE_TEST_SUITE_P(PlaceIndex, EveryMethod,
                         ::testing::Values(IndexMethod::kVocabularyTree, IndexMethod::kHashBow, IndexMethod::kHbst),
                         [](const ::testing::TestParamInfo<IndexMethod>& info) { return ToString(info.param); });

TEST(PlaceIndex, ACheckpointLoadsOnlyIntoTheIndexThatMadeIt) {
  const DemoSequence& demo = Demo();
  test::TempDir dir;
  LoopDetector detector(MakeIndex(IndexMethod::kHbst), LoopDetectorOptions{});
  RunDemo(&detector, 0, 20);
  detector.Save(dir.file("hbst.ldck"));
  const std::string path = dir.file("hbst.ldck");
  EXPECT_TRUE(test::ThrowsWith<FormatError>(
      [&] { LoopDetector::Load(path, MakeIndex(IndexMethod::kVocabularyTree), LoopDetectorOptions{}); },
      {path + ": ", "made by another index", "hbst", "vocabulary_tree"}));
  EXPECT_TRUE(test::ThrowsWith<FormatError>([&] { LoopDetector::Load(path, demo.vocabulary, LoopDetectorOptions{}); },
                                            {path + ": ", "hbst"}));
  PlaceIndexOptions other = OptionsOf(IndexMethod::kHbst);
  other.hbst.max_leaf_size = 50;  // the same method with other parameters
  EXPECT_TRUE(test::ThrowsWith<FormatError>(
      [&] { LoopDetector::Load(path, MakePlaceIndex(other, nullptr, 0), LoopDetectorOptions{}); }, {path + ": ", "max_leaf_size"}));
  EXPECT_EQ(LoopDetector::Load(path, MakeIndex(IndexMethod::kHbst), LoopDetectorOptions{}).num_frames(), 20u);
}

TEST(PlaceIndex, MethodNamesRoundTripAndUnknownNamesListTheValidOnes) {
  for (IndexMethod m : {IndexMethod::kVocabularyTree, IndexMethod::kHashBow, IndexMethod::kHbst})
    EXPECT_EQ(ParseIndexMethod(ToString(m)), m);
  EXPECT_EQ(ParseIndexMethod("Vocabulary-Tree"), IndexMethod::kVocabularyTree);
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>([] { ParseIndexMethod("bow"); },
                                                     {"'bow'", "vocabulary_tree, hashbow, hbst"}));
  EXPECT_TRUE(test::ThrowsWith<InvalidArgumentError>([] { MakePlaceIndex(PlaceIndexOptions{}, nullptr, 2); },
                                                     {"vocabulary_tree needs a vocabulary"}));
}

}  // namespace
}  // namespace loopdetect
