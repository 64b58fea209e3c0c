// The direct index of a transformed frame from its rows' (node, row) pairs: shared by the ORB
// vocabulary and the descriptor vocabularies of other kinds.
#pragma once

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "loopdetect/bow_vector.h"

namespace loopdetect::internal {

// Sorts the pairs and groups the rows by node (nodes ascending, rows ascending within a node).
inline void BuildDirectIndex(std::vector<std::pair<NodeId, std::uint32_t>>* node_features, FeatureVector* direct_index) {
  std::sort(node_features->begin(), node_features->end());
  direct_index->nodes.clear();
  direct_index->offsets.clear();
  direct_index->feature_indices.clear();
  direct_index->feature_indices.reserve(node_features->size());
  for (const auto& [node, feature] : *node_features) {
    if (direct_index->nodes.empty() || direct_index->nodes.back() != node) {
      direct_index->nodes.push_back(node);
      direct_index->offsets.push_back(static_cast<std::uint32_t>(direct_index->feature_indices.size()));
    }
    direct_index->feature_indices.push_back(feature);
  }
  if (!direct_index->nodes.empty()) direct_index->offsets.push_back(static_cast<std::uint32_t>(direct_index->feature_indices.size()));
}

}  // namespace loopdetect::internal
