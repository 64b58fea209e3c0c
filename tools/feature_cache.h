// On-disk cache of a sequence's ORB features, keyed by everything they depend on (the frame
// list and the extractor options), so that re-running a sequence with other detector settings
// skips extraction. One file per key, written atomically.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/features.h"

namespace loopdetect::cli {

// Hex key of the features of `dataset` extracted with `options`.
std::string FeatureCacheKey(const Dataset& dataset, const FeatureExtractorOptions& options);

// The cached features, or nullopt when the cache has no (valid) file for the key.
std::optional<std::vector<Features>> LoadCachedFeatures(const std::string& cache_dir, const std::string& key,
                                                        std::size_t expected_frames);
void SaveCachedFeatures(const std::string& cache_dir, const std::string& key, const std::vector<Features>& features);

}  // namespace loopdetect::cli
