// Descriptor matching for geometric verification (internal).
#pragma once

#include <string>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/features.h"
#include "loopdetect/geometric_verification.h"

namespace loopdetect::internal {

// InvalidArgumentError (naming `what`) unless keypoints and descriptors have the same size.
void ValidateFeatures(const Features& features, const std::string& what);

// InvalidArgumentError (naming `what`) unless `fv` is well formed for `num_features` features:
// offsets consistent with nodes and feature_indices, nodes strictly ascending, every feature index
// < num_features and listed at most once.
void ValidateFeatureVector(const FeatureVector& fv, std::size_t num_features, const std::string& what);

// max_hamming (bits of a 256-bit descriptor) for a binary descriptor `width` bits wide.
int ScaledMaxHamming(int max_hamming, int width);
// Matches with options.method (kDirectIndex or kExhaustive; kNone gives no match), applying
// max_hamming (ORB; scaled by width / 256 for other binary kinds; float kinds: no bound), the
// ratio test (on Hamming or L2 distances), one query feature per match feature (lowest distance, then lowest
// query index) and, with options.mutual, the cross-check. Inputs must be validated. Ascending by
// query_index. InvalidArgumentError naming both kinds when the two Features differ in kind.
std::vector<FeatureMatch> MatchFeatures(const GeometricVerificationOptions& options, const Features& query,
                                        const FeatureVector& query_fv, const Features& match,
                                        const FeatureVector& match_fv);

}  // namespace loopdetect::internal
