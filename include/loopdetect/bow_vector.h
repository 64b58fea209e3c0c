// Bag-of-words vector and direct index (feature vector) produced by Vocabulary::Transform.
#pragma once

#include <cstdint>
#include <vector>

namespace loopdetect {

using WordId = std::uint32_t;
using NodeId = std::uint32_t;

struct BowEntry {
  WordId word = 0;
  double weight = 0.0;

  friend bool operator==(const BowEntry& a, const BowEntry& b) { return a.word == b.word && a.weight == b.weight; }
};

// Sparse word histogram: entries sorted by word id, each word once, normalised as the
// vocabulary's scoring requires. A flat sorted array so that two vectors score by one merge.
struct BowVector {
  std::vector<BowEntry> entries;

  std::size_t size() const { return entries.size(); }
  bool empty() const { return entries.empty(); }
  // Weight of `word`, 0 if absent (binary search).
  double WeightOf(WordId word) const;

  friend bool operator==(const BowVector& a, const BowVector& b) { return a.entries == b.entries; }
};

// Direct index: for each vocabulary node at a chosen level, the indices of the image's features
// whose descriptors pass through it. Flat CSR layout: the features under nodes[i] are
// feature_indices[offsets[i] .. offsets[i+1]).
struct FeatureVector {
  std::vector<NodeId> nodes;                  // ascending
  std::vector<std::uint32_t> offsets;         // nodes.size() + 1 entries (empty when no nodes)
  std::vector<std::uint32_t> feature_indices; // ascending within each node

  std::size_t num_nodes() const { return nodes.size(); }
  const std::uint32_t* begin_of(std::size_t i) const { return feature_indices.data() + offsets[i]; }
  const std::uint32_t* end_of(std::size_t i) const { return feature_indices.data() + offsets[i + 1]; }
  std::size_t count_of(std::size_t i) const { return offsets[i + 1] - offsets[i]; }

  friend bool operator==(const FeatureVector& a, const FeatureVector& b) {
    return a.nodes == b.nodes && a.offsets == b.offsets && a.feature_indices == b.feature_indices;
  }
};

}  // namespace loopdetect
