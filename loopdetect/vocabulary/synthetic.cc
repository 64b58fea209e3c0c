// Synthetic vocabularies for benchmarks and tests (see vocabulary_access.h).
#include <cstdint>
#include <string>

#include "loopdetect/core/random.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect::internal {

Vocabulary MakeSyntheticVocabulary(int k, int L, std::uint64_t seed) {
  if (k < 2 || k > 255 || L < 1 || L > 16)
    throw InvalidArgumentError("MakeSyntheticVocabulary: need 2 <= k <= 255 and 1 <= L <= 16 (got k = " +
                               std::to_string(k) + ", L = " + std::to_string(L) + ")");
  constexpr std::uint64_t kMaxNodes = std::uint64_t{1} << 26;
  std::uint64_t level_size = 1, nodes = 1;
  for (int level = 1; level <= L; ++level) {
    level_size *= static_cast<std::uint64_t>(k);
    nodes += level_size;
    if (nodes > kMaxNodes)
      throw InvalidArgumentError("MakeSyntheticVocabulary: k = " + std::to_string(k) + ", L = " + std::to_string(L) +
                                 " gives more than 2^26 nodes");
  }
  const std::uint64_t leaves = level_size;
  const std::size_t n = static_cast<std::size_t>(nodes);
  const std::size_t first_leaf = n - static_cast<std::size_t>(leaves);

  Vocabulary v;
  VocabularyAccess::branching(v) = k;
  VocabularyAccess::levels(v) = L;
  VocabularyAccess::weighting(v) = WeightingType::kTfIdf;
  VocabularyAccess::scoring(v) = ScoringType::kL1;
  auto& descriptors = VocabularyAccess::descriptors(v);
  auto& parent = VocabularyAccess::parent(v);
  auto& first_child = VocabularyAccess::first_child(v);
  auto& child_count = VocabularyAccess::child_count(v);
  auto& node_word = VocabularyAccess::node_word(v);
  auto& word_node = VocabularyAccess::word_node(v);
  auto& word_weight = VocabularyAccess::word_weight(v);
  descriptors.resize(n);
  parent.resize(n);
  first_child.resize(n);
  child_count.resize(n);
  node_word.resize(n);
  word_node.resize(static_cast<std::size_t>(leaves));
  word_weight.resize(static_cast<std::size_t>(leaves));

  Random rng(seed);
  // The root's descriptor is never compared (and the text formats do not store it): zero, as the
  // trainer leaves it. Its children derive from a random centre.
  Descriptor256 centre;
  for (auto& w : centre.words) w = rng.Next();
  // Breadth-first complete tree: the children of node i are k*i+1 .. k*i+k.
  for (std::size_t i = 0; i < n; ++i) {
    parent[i] = i == 0 ? 0 : static_cast<NodeId>((i - 1) / static_cast<std::size_t>(k));
    if (i > 0) {
      const Descriptor256& p = parent[i] == 0 ? centre : descriptors[parent[i]];
      for (int w = 0; w < 4; ++w) descriptors[i].words[w] = p.words[w] ^ (rng.Next() & rng.Next());
    }
    if (i < first_leaf) {
      first_child[i] = static_cast<NodeId>(static_cast<std::size_t>(k) * i + 1);
      child_count[i] = static_cast<std::uint16_t>(k);
      node_word[i] = kNoWord;
    } else {
      const auto word = static_cast<WordId>(i - first_leaf);
      first_child[i] = 0;
      child_count[i] = 0;
      node_word[i] = word;
      word_node[word] = static_cast<NodeId>(i);
      word_weight[word] = 0.5 + 9.5 * rng.Uniform();
    }
  }
  VocabularyAccess::Validate(v, "synthetic vocabulary");
  return v;
}

}  // namespace loopdetect::internal
