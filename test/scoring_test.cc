#include "loopdetect/scoring.h"

#include <cmath>

#include <gtest/gtest.h>

#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

BowVector Vec(std::vector<BowEntry> entries) { return BowVector{std::move(entries)}; }

// a = {1: .5, 2: .3, 4: .2}, b = {2: .4, 3: .1, 4: .5}  (both L1-normalised)
const BowVector kA = Vec({{1, 0.5}, {2, 0.3}, {4, 0.2}});
const BowVector kB = Vec({{2, 0.4}, {3, 0.1}, {4, 0.5}});

TEST(Scoring, L1MatchesHandComputedValue) {
  // 1 - 0.5 * (|.5| + |.3-.4| + |.1| + |.2-.5|) = 1 - 0.5 * 1.0
  EXPECT_NEAR(Score(ScoringType::kL1, kA, kB), 0.5, 1e-12);
}

TEST(Scoring, ChiSquareMatchesHandComputedValue) {
  const double expected = 2.0 * (0.3 * 0.4 / 0.7 + 0.2 * 0.5 / 0.7);
  EXPECT_NEAR(Score(ScoringType::kChiSquare, kA, kB), expected, 1e-12);
}

TEST(Scoring, BhattacharyyaMatchesHandComputedValue) {
  EXPECT_NEAR(Score(ScoringType::kBhattacharyya, kA, kB), std::sqrt(0.12) + std::sqrt(0.1), 1e-12);
}

TEST(Scoring, KlIsExpOfDbow2Divergence) {
  const double eps = std::log(std::numeric_limits<double>::epsilon());
  const double d = 0.5 * (std::log(0.5) - eps) + 0.3 * std::log(0.3 / 0.4) + 0.2 * std::log(0.2 / 0.5);
  EXPECT_NEAR(Score(ScoringType::kKL, kA, kB), std::exp(-d), 1e-12);
}

TEST(Scoring, L2AndDotProductMatchHandComputedValues) {
  BowVector a = Vec({{1, 3.0}, {2, 4.0}});
  BowVector b = Vec({{2, 1.0}, {5, 1.0}});
  Normalize(NormType::kL2, &a);  // {.6, .8}
  Normalize(NormType::kL2, &b);  // {1/sqrt2, 1/sqrt2}
  const double dot = 0.8 / std::sqrt(2.0);
  EXPECT_NEAR(Score(ScoringType::kDotProduct, a, b), dot, 1e-12);
  EXPECT_NEAR(Score(ScoringType::kL2, a, b), 1.0 - std::sqrt(1.0 - dot), 1e-12);
}

TEST(Scoring, IdenticalVectorsScoreOneForEveryScoring) {
  for (ScoringType s : {ScoringType::kL1, ScoringType::kL2, ScoringType::kChiSquare, ScoringType::kKL,
                        ScoringType::kBhattacharyya, ScoringType::kDotProduct}) {
    BowVector v = Vec({{3, 2.0}, {7, 1.0}, {9, 5.0}});
    Normalize(RequiredNorm(s), &v);
    EXPECT_NEAR(Score(s, v, v), 1.0, 1e-12) << ToString(s);
  }
}

TEST(Scoring, DisjointVectorsScoreZero) {
  const BowVector a = Vec({{1, 1.0}});
  const BowVector b = Vec({{2, 1.0}});
  for (ScoringType s : {ScoringType::kL1, ScoringType::kL2, ScoringType::kChiSquare, ScoringType::kBhattacharyya,
                        ScoringType::kDotProduct}) {
    EXPECT_NEAR(Score(s, a, b), 0.0, 1e-12) << ToString(s);
  }
  EXPECT_LT(Score(ScoringType::kKL, a, b), 1e-10);
}

TEST(Scoring, NormalizeL1AndL2GiveUnitNorm) {
  BowVector v = Vec({{0, 1.0}, {1, 3.0}});
  Normalize(NormType::kL1, &v);
  EXPECT_DOUBLE_EQ(v.entries[0].weight, 0.25);
  EXPECT_DOUBLE_EQ(v.entries[1].weight, 0.75);
  Normalize(NormType::kL2, &v);
  EXPECT_NEAR(v.entries[0].weight * v.entries[0].weight + v.entries[1].weight * v.entries[1].weight, 1.0, 1e-12);
}

TEST(Scoring, NamesRoundTripAndUnknownNamesAreRejected) {
  for (ScoringType s : {ScoringType::kL1, ScoringType::kL2, ScoringType::kChiSquare, ScoringType::kKL,
                        ScoringType::kBhattacharyya, ScoringType::kDotProduct})
    EXPECT_EQ(ParseScoring(ToString(s)), s);
  for (WeightingType w : {WeightingType::kTfIdf, WeightingType::kTf, WeightingType::kIdf, WeightingType::kBinary})
    EXPECT_EQ(ParseWeighting(ToString(w)), w);
  EXPECT_THROW(ParseScoring("cosine"), InvalidArgumentError);
  EXPECT_THROW(ParseWeighting("bm25"), InvalidArgumentError);
}

TEST(BowVector, WeightOfFindsPresentWordsAndZeroForAbsent) {
  EXPECT_DOUBLE_EQ(kA.WeightOf(2), 0.3);
  EXPECT_DOUBLE_EQ(kA.WeightOf(3), 0.0);
}

}  // namespace
}  // namespace loopdetect
