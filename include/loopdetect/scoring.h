// Word weighting and bag-of-words similarity, with DBoW2's semantics.
#pragma once

#include <string>

#include "loopdetect/bow_vector.h"

namespace loopdetect {

// Numeric values are DBoW2's, so that they round-trip through DBoW2 / ORB-SLAM files.
enum class WeightingType : int { kTfIdf = 0, kTf = 1, kIdf = 2, kBinary = 3 };
enum class ScoringType : int { kL1 = 0, kL2 = 1, kChiSquare = 2, kKL = 3, kBhattacharyya = 4, kDotProduct = 5 };

enum class NormType { kNone, kL1, kL2 };

// The norm a BowVector must have before `scoring` applies to it: L1 for L1, chi-square, KL and
// Bhattacharyya; L2 for L2 and dot product (DBoW2 leaves dot product unnormalised; we L2-normalise
// so that, like every other score here, identical vectors score 1).
NormType RequiredNorm(ScoringType scoring);

// Scales `v` to unit norm (no-op on an empty vector or kNone).
void Normalize(NormType norm, BowVector* v);

// Similarity of two vectors normalised with RequiredNorm(scoring); 1 for identical vectors,
// 0 for vectors with no word in common (KL: see below), higher is more similar.
//  L1:            1 - 0.5 * sum |a_i - b_i|                 (DBoW2 L1_NORM)
//  L2:            1 - sqrt(1 - sum a_i b_i)                 (DBoW2 L2_NORM)
//  chi-square:    2 * sum a_i b_i / (a_i + b_i)             (DBoW2 CHI_SQUARE)
//  KL:            exp(-D), D = DBoW2's KL divergence sum a_i log(a_i / b_i) with b_i = eps where
//                 absent; DBoW2 returns D itself (0 = identical), we map it to (0, 1].
//  Bhattacharyya: sum sqrt(a_i b_i)                         (DBoW2 BHATTACHARYYA)
//  dot product:   sum a_i b_i on L2-normalised vectors (cosine similarity)
double Score(ScoringType scoring, const BowVector& a, const BowVector& b);

std::string ToString(WeightingType weighting);  // "tf-idf", "tf", "idf", "binary"
std::string ToString(ScoringType scoring);      // "l1", "l2", "chi-square", "kl", "bhattacharyya", "dot-product"
// Parse the names above (case-insensitive); InvalidArgumentError listing the valid names.
WeightingType ParseWeighting(const std::string& name);
ScoringType ParseScoring(const std::string& name);

}  // namespace loopdetect
