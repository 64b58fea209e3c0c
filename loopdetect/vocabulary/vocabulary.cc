#include "loopdetect/vocabulary.h"

#include <algorithm>
#include <climits>
#include <cstring>
#include <fstream>
#include <queue>
#include <utility>

#include "loopdetect/core/checksum.h"
#include "loopdetect/core/huge_pages.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/direct_index.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect {
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

template <typename T>
void HashVector(internal::Hasher* h, const std::vector<T>& v) {
  // Blocks must be multiples of 32 bytes except the last: hash the size first in its own block.
  std::uint64_t header[4] = {v.size(), sizeof(T), 0, 0};
  h->Update(header, sizeof(header));
  const std::size_t bytes = v.size() * sizeof(T);
  const std::size_t whole = bytes / 32 * 32;
  h->Update(v.data(), whole);
  std::uint8_t tail[32] = {};
  std::memcpy(tail, reinterpret_cast<const std::uint8_t*>(v.data()) + whole, bytes - whole);
  h->Update(tail, sizeof(tail));
}

}  // namespace

void VocabularyAccess::Validate(Vocabulary& v, const std::string& source) {
  const std::size_t n = v.descriptors_.size();
  const std::size_t w = v.word_node_.size();
  auto fail = [&](const std::string& what) { throw FormatError(source + ": invalid vocabulary tree: " + what); };
  if (n == 0) fail("no nodes");
  if (w == 0) fail("no words");
  if (n >= kNoWord || w >= kNoWord) fail("too many nodes");
  if (v.parent_.size() != n || v.first_child_.size() != n || v.child_count_.size() != n || v.node_word_.size() != n)
    fail("node arrays of different lengths");
  if (v.word_weight_.size() != w) fail("word arrays of different lengths");
  if (v.branching_ < 1 || v.levels_ < 1) fail("branching and levels must be positive");
  v.depth_.assign(n, 0);
  NodeId expected_next_child = 1;  // breadth-first: children blocks appear in parent order
  std::size_t leaves = 0;
  for (NodeId node = 0; node < n; ++node) {
    const std::size_t count = v.child_count_[node];
    if (count > 0) {
      const std::size_t first = v.first_child_[node];
      if (first != expected_next_child || first + count > n) fail("children of node " + std::to_string(node) + " out of order");
      for (std::size_t c = first; c < first + count; ++c) {
        if (v.parent_[c] != node) fail("node " + std::to_string(c) + " has a wrong parent");
        if (v.depth_[node] >= 254) fail("deeper than 254 levels");
        v.depth_[c] = static_cast<std::uint8_t>(v.depth_[node] + 1);
      }
      expected_next_child = static_cast<NodeId>(first + count);
      if (v.node_word_[node] != kNoWord) fail("internal node " + std::to_string(node) + " has a word");
    } else {
      const WordId word = v.node_word_[node];
      if (node == 0) fail("the root has no children");
      if (word >= w || v.word_node_[word] != node) fail("leaf " + std::to_string(node) + " has no valid word");
      ++leaves;
    }
  }
  if (expected_next_child != n) fail("nodes not reachable from the root");
  if (leaves != w) fail("words and leaves differ in number");
  for (double weight : v.word_weight_) {
    if (!(weight >= 0.0) || weight > 1e300) fail("negative or non-finite word weight");
  }
  internal::Hasher h(0x6c6f6f70646574ull);
  std::uint64_t header[4] = {static_cast<std::uint64_t>(v.branching_), static_cast<std::uint64_t>(v.levels_),
                             static_cast<std::uint64_t>(v.weighting_), 0};
  h.Update(header, sizeof(header));
  HashVector(&h, v.descriptors_);
  HashVector(&h, v.parent_);
  HashVector(&h, v.child_count_);
  HashVector(&h, v.node_word_);
  HashVector(&h, v.word_weight_);
  v.checksum_ = h.Finish();
}

Vocabulary Vocabulary::FromNodes(int branching, int levels, WeightingType weighting, ScoringType scoring,
                                 const std::vector<VocabularyNodeRecord>& records, const std::string& source) {
  auto fail = [&](const std::string& what) { throw FormatError(source + ": invalid vocabulary tree: " + what); };
  const std::size_t n = records.size();
  if (n < 2) fail("fewer than two nodes");
  // Children lists in CSR form, in record order.
  std::vector<std::uint32_t> child_offsets(n + 1, 0);
  std::int64_t root = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t p = records[i].parent;
    if (p < 0) {
      if (root >= 0) fail("more than one root (records " + std::to_string(root) + " and " + std::to_string(i) + ")");
      root = static_cast<std::int64_t>(i);
    } else if (p >= static_cast<std::int64_t>(n) || p == static_cast<std::int64_t>(i)) {
      fail("record " + std::to_string(i) + " has parent " + std::to_string(p) + " out of range");
    } else {
      ++child_offsets[static_cast<std::size_t>(p) + 1];
    }
  }
  if (root < 0) fail("no root");
  for (std::size_t i = 0; i < n; ++i) child_offsets[i + 1] += child_offsets[i];
  std::vector<std::uint32_t> children(n - 1);
  {
    std::vector<std::uint32_t> fill(child_offsets.begin(), child_offsets.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      if (records[i].parent >= 0) children[fill[static_cast<std::size_t>(records[i].parent)]++] = static_cast<std::uint32_t>(i);
    }
  }
  Vocabulary v;
  v.branching_ = branching;
  v.levels_ = levels;
  v.weighting_ = weighting;
  v.scoring_ = scoring;
  std::vector<std::uint32_t> order;  // breadth-first record indices
  order.reserve(n);
  order.push_back(static_cast<std::uint32_t>(root));
  internal::ReserveHuge(&v.descriptors_, n);
  internal::ReserveHuge(&v.parent_, n);
  internal::ReserveHuge(&v.first_child_, n);
  internal::ReserveHuge(&v.child_count_, n);
  internal::ReserveHuge(&v.node_word_, n);
  for (std::size_t pos = 0; pos < order.size(); ++pos) {
    const std::uint32_t rec = order[pos];
    const std::uint32_t count = child_offsets[rec + 1] - child_offsets[rec];
    if (count > 65535) fail("node with more than 65535 children");
    v.first_child_.push_back(count ? static_cast<NodeId>(order.size()) : 0);
    v.child_count_.push_back(static_cast<std::uint16_t>(count));
    for (std::uint32_t c = child_offsets[rec]; c < child_offsets[rec + 1]; ++c) {
      if (order.size() >= n) fail("cycle in parent links");
      order.push_back(children[c]);
    }
  }
  if (order.size() != n) fail(std::to_string(n - order.size()) + " records not reachable from the root");
  std::vector<NodeId> position(n);
  for (std::size_t pos = 0; pos < n; ++pos) position[order[pos]] = static_cast<NodeId>(pos);
  std::size_t num_words = 0;
  for (const VocabularyNodeRecord& r : records) num_words += r.word_id >= 0;
  v.word_node_.assign(num_words, kNoWord);
  v.word_weight_.assign(num_words, 0.0);
  for (std::size_t pos = 0; pos < n; ++pos) {
    const VocabularyNodeRecord& r = records[order[pos]];
    v.descriptors_.push_back(r.descriptor);
    v.parent_.push_back(r.parent < 0 ? 0 : position[static_cast<std::size_t>(r.parent)]);
    if (r.word_id >= 0) {
      if (r.word_id >= static_cast<std::int64_t>(num_words)) fail("word id " + std::to_string(r.word_id) + " out of range");
      const auto word = static_cast<WordId>(r.word_id);
      if (v.word_node_[word] != kNoWord) fail("word id " + std::to_string(r.word_id) + " used twice");
      v.word_node_[word] = static_cast<NodeId>(pos);
      v.word_weight_[word] = r.weight;
      v.node_word_.push_back(word);
    } else {
      v.node_word_.push_back(kNoWord);
    }
  }
  VocabularyAccess::Validate(v, source);
  return v;
}

WordId Vocabulary::TransformOne(const Descriptor256& d, int levels_up, NodeId* node_at_level) const {
  const int target_depth = std::max(1, levels_ - levels_up);
  NodeId node = 0;
  int depth = 0;
  while (child_count_[node] != 0) {
    const NodeId first = first_child_[node];
    const Descriptor256* child = descriptors_.data() + first;
    const int count = child_count_[node];
    int best = 0;
    int best_distance = INT_MAX;
    for (int c = 0; c < count; ++c) {
      const int distance = HammingDistance(child[c], d);
      if (distance < best_distance) {
        best_distance = distance;
        best = c;
      }
    }
    node = first + static_cast<NodeId>(best);
    if (++depth == target_depth && node_at_level) *node_at_level = node;
  }
  if (node_at_level && depth < target_depth) *node_at_level = node;
  return node_word_[node];
}

// The walk of one descriptor is a chain of dependent cache misses (one block of children per
// level); walking a group of descriptors level by level, with the next blocks prefetched,
// overlaps those misses. Same result as TransformOne for each descriptor.
void Vocabulary::WalkBatch(const Descriptor256* descriptors, std::size_t count, int levels_up, WordId* words,
                           NodeId* nodes_at_level) const {
  constexpr std::size_t kGroup = 8;
  const int target_depth = std::max(1, levels_ - levels_up);
  for (std::size_t base = 0; base < count; base += kGroup) {
    const std::size_t n = std::min(kGroup, count - base);
    NodeId node[kGroup] = {};
    bool active[kGroup];
    std::size_t remaining = n;
    for (std::size_t g = 0; g < n; ++g) {
      active[g] = child_count_[0] != 0;
      if (!active[g]) --remaining;
      nodes_at_level[base + g] = 0;
    }
    for (int depth = 1; remaining > 0; ++depth) {
      for (std::size_t g = 0; g < n; ++g)
        if (active[g]) __builtin_prefetch(descriptors_.data() + first_child_[node[g]]);
      for (std::size_t g = 0; g < n; ++g) {
        if (!active[g]) continue;
        const Descriptor256& d = descriptors[base + g];
        const NodeId first = first_child_[node[g]];
        const Descriptor256* child = descriptors_.data() + first;
        const int children = child_count_[node[g]];
        int best = 0;
        int best_distance = INT_MAX;
        for (int c = 0; c < children; ++c) {
          const int distance = HammingDistance(child[c], d);
          if (distance < best_distance) {
            best_distance = distance;
            best = c;
          }
        }
        node[g] = first + static_cast<NodeId>(best);
        if (depth <= target_depth) nodes_at_level[base + g] = node[g];
        if (child_count_[node[g]] == 0) {
          active[g] = false;
          --remaining;
        }
      }
    }
    for (std::size_t g = 0; g < n; ++g) words[base + g] = node_word_[node[g]];
  }
}

BowVector Vocabulary::Transform(const std::vector<Descriptor256>& descriptors) const {
  BowVector bow;
  Transform(descriptors, 0, &bow, nullptr);
  return bow;
}

void Vocabulary::Transform(const std::vector<Descriptor256>& descriptors, int levels_up, BowVector* bow,
                           FeatureVector* direct_index) const {
  if (empty()) throw InvalidArgumentError("Vocabulary::Transform on an empty vocabulary");
  bow->entries.clear();
  std::vector<BowEntry> words;
  words.reserve(descriptors.size());
  std::vector<std::pair<NodeId, std::uint32_t>> node_features;
  if (direct_index) node_features.reserve(descriptors.size());
  std::vector<WordId> all_words(descriptors.size());
  std::vector<NodeId> all_nodes(descriptors.size());
  WalkBatch(descriptors.data(), descriptors.size(), levels_up, all_words.data(), all_nodes.data());
  for (std::size_t i = 0; i < descriptors.size(); ++i) {
    const NodeId node = all_nodes[i];
    const WordId word = all_words[i];
    const double weight = word_weight_[word];
    if (weight <= 0.0) continue;  // DBoW2: a word in every training image carries no information
    words.push_back({word, weight});
    if (direct_index) node_features.emplace_back(node, static_cast<std::uint32_t>(i));
  }
  std::sort(words.begin(), words.end(), [](const BowEntry& a, const BowEntry& b) { return a.word < b.word; });
  // TF and TF-IDF accumulate a word's weight per occurrence; IDF and binary count it once.
  const bool accumulate = weighting_ == WeightingType::kTf || weighting_ == WeightingType::kTfIdf;
  for (const BowEntry& e : words) {
    if (!bow->entries.empty() && bow->entries.back().word == e.word) {
      if (accumulate) bow->entries.back().weight += e.weight;
    } else {
      bow->entries.push_back(e);
    }
  }
  Normalize(RequiredNorm(scoring_), bow);
  if (direct_index) internal::BuildDirectIndex(&node_features, direct_index);
}

bool operator==(const Vocabulary& a, const Vocabulary& b) {
  return a.branching_ == b.branching_ && a.levels_ == b.levels_ && a.weighting_ == b.weighting_ &&
         a.scoring_ == b.scoring_ && a.descriptors_ == b.descriptors_ && a.parent_ == b.parent_ &&
         a.first_child_ == b.first_child_ && a.child_count_ == b.child_count_ && a.node_word_ == b.node_word_ &&
         a.word_node_ == b.word_node_ && a.word_weight_ == b.word_weight_;
}

Vocabulary Vocabulary::Load(const std::string& path) {
  char head[16] = {};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open vocabulary file");
    in.read(head, sizeof(head));
    if (in.gcount() == 0) throw FormatError(path + ": empty file, not a vocabulary");
  }
  if (std::memcmp(head, internal::kVocabularyMagic, sizeof(internal::kVocabularyMagic)) == 0)
    return internal::ReadBinaryVocabulary(path);
  const bool gzip = static_cast<unsigned char>(head[0]) == 0x1f && static_cast<unsigned char>(head[1]) == 0x8b;
  if (gzip || std::strncmp(head, "%YAML", 5) == 0 || EndsWith(path, ".yml") || EndsWith(path, ".yaml"))
    return internal::ReadDbow2Yaml(path);
  if (head[0] >= '0' && head[0] <= '9') return internal::ReadOrbVocText(path);
  throw FormatError(path + ": unrecognised vocabulary format (expected loopdetect binary, DBoW2 .yml[.gz] or ORBvoc .txt)");
}

void Vocabulary::Save(const std::string& path) const {
  if (empty()) throw InvalidArgumentError("cannot save an empty vocabulary to " + path);
  if (EndsWith(path, ".txt")) return internal::WriteOrbVocText(*this, path);
  if (EndsWith(path, ".yml") || EndsWith(path, ".yml.gz") || EndsWith(path, ".yaml"))
    return internal::WriteDbow2Yaml(*this, path);
  if (EndsWith(path, ".ldv")) return internal::WriteBinaryVocabulary(*this, path);
  throw InvalidArgumentError(path + ": unknown vocabulary extension (use .ldv, .txt, .yml or .yml.gz)");
}

}  // namespace loopdetect
