#include "loopdetect/index/hbst_tree.h"

#include <algorithm>
#include <array>
#include <cstdlib>

namespace loopdetect::internal {

int ChooseSplitBit(const Descriptor256* descriptors, std::size_t count, const std::bitset<Descriptor256::kBits>& used,
                   double tolerance) {
  if (count < 2) return -1;
  // Bit counts with 8-bit counters packed 8 to a word: byte value v adds kSpread[v] (bit b of v
  // moved to byte b), 32 adds per descriptor instead of one per set bit; flushed before a
  // counter can overflow.
  static constexpr std::array<std::uint64_t, 256> kSpread = [] {
    std::array<std::uint64_t, 256> t{};
    for (int v = 0; v < 256; ++v)
      for (int b = 0; b < 8; ++b)
        if ((v >> b) & 1) t[v] |= std::uint64_t{1} << (8 * b);
    return t;
  }();
  std::array<std::uint32_t, Descriptor256::kBits> ones{};
  std::array<std::uint64_t, Descriptor256::kBytes> packed{};
  auto flush = [&] {
    for (int j = 0; j < Descriptor256::kBytes; ++j) {
      for (int b = 0; b < 8; ++b) ones[j * 8 + b] += static_cast<std::uint32_t>((packed[j] >> (8 * b)) & 0xffu);
      packed[j] = 0;
    }
  };
  int pending = 0;
  for (std::size_t i = 0; i < count; ++i) {
    for (int w = 0; w < 4; ++w) {
      const std::uint64_t x = descriptors[i].words[w];
      for (int k = 0; k < 8; ++k) packed[w * 8 + k] += kSpread[(x >> (8 * k)) & 0xffu];
    }
    if (++pending == 255) {
      flush();
      pending = 0;
    }
  }
  flush();
  // |mean - 0.5| compared as |2 ones - count| (integers) so that ties are exact.
  const auto n = static_cast<std::int64_t>(count);
  int best = -1;
  std::int64_t best_imbalance = n + 1;
  for (int b = 0; b < Descriptor256::kBits; ++b) {
    if (used[b] || ones[b] == 0 || ones[b] == count) continue;
    const std::int64_t imbalance = std::llabs(2 * static_cast<std::int64_t>(ones[b]) - n);
    if (imbalance < best_imbalance) {
      best_imbalance = imbalance;
      best = b;
    }
  }
  if (best < 0 || static_cast<double>(best_imbalance) > 2.0 * tolerance * static_cast<double>(n)) return -1;
  return best;
}

HbstTree::HbstTree(const HbstOptions& options) : options_(options) {
  nodes_.push_back(Node{-1, 0});
  depth_.push_back(0);
  parent_.push_back(kNone);
  leaves_.emplace_back();
  num_leaves_ = 1;
}

void HbstTree::DescendAll(const Descriptor256* descriptors, std::size_t count, std::uint32_t* leaves) const {
  constexpr std::size_t kLanes = 8;
  std::size_t i = 0;
  for (; i + kLanes <= count; i += kLanes) {
    std::uint32_t node[kLanes] = {};
    bool active = true;
    while (active) {
      active = false;
      for (std::size_t k = 0; k < kLanes; ++k) {
        const Node n = nodes_[node[k]];
        if (n.bit < 0) continue;
        node[k] = n.index + static_cast<std::uint32_t>(descriptors[i + k].Bit(n.bit));
        active = true;
      }
    }
    for (std::size_t k = 0; k < kLanes; ++k) leaves[i + k] = node[k];
  }
  for (; i < count; ++i) leaves[i] = Descend(descriptors[i]);
}

void HbstTree::AddFrame(FrameId frame, const Descriptor256* descriptors, std::size_t count) {
  scratch_leaves_.resize(count);
  DescendAll(descriptors, count, scratch_leaves_.data());
  touched_.clear();
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t node = scratch_leaves_[i];
    leaves_[nodes_[node].index].push_back(Entry{descriptors[i], frame, static_cast<std::uint32_t>(i)});
    touched_.push_back(node);
  }
  // Leaves are checked once the whole frame is in (not after each descriptor), as in HBST: one
  // split decision per leaf and frame, on all the descriptors it then holds.
  std::sort(touched_.begin(), touched_.end());
  touched_.erase(std::unique(touched_.begin(), touched_.end()), touched_.end());
  for (const std::uint32_t node : touched_) SplitRecursively(node);
}

void HbstTree::SplitRecursively(std::uint32_t root) {
  std::vector<std::uint32_t> pending = {root};
  while (!pending.empty()) {
    const std::uint32_t node = pending.back();
    pending.pop_back();
    if (nodes_[node].bit >= 0) continue;
    const std::uint32_t slot = nodes_[node].index;
    if (leaves_[slot].size() <= static_cast<std::size_t>(options_.max_leaf_size)) continue;
    if (depth_[node] >= static_cast<std::uint32_t>(options_.max_depth)) continue;
    std::bitset<Descriptor256::kBits> used;
    for (std::uint32_t n = parent_[node]; n != kNone; n = parent_[n]) used.set(nodes_[n].bit);
    const Leaf& full = leaves_[slot];
    scratch_descriptors_.clear();
    for (const Entry& e : full) scratch_descriptors_.push_back(e.descriptor);
    const int bit = ChooseSplitBit(scratch_descriptors_.data(), scratch_descriptors_.size(), used, options_.split_balance_tolerance);
    if (bit < 0) continue;

    std::size_t ones = 0;
    for (const Descriptor256& d : scratch_descriptors_) ones += d.Bit(bit);
    Leaf sides[2];
    sides[0].reserve(full.size() - ones);
    sides[1].reserve(ones);
    for (const Entry& e : full) sides[e.descriptor.Bit(bit)].push_back(e);
    // Child 0 reuses the leaf's slot, child 1 takes a new one; children are adjacent nodes.
    const auto first_child = static_cast<std::uint32_t>(nodes_.size());
    const auto new_slot = static_cast<std::uint32_t>(leaves_.size());
    leaves_[slot] = std::move(sides[0]);  // `full` is not used after this
    leaves_.push_back(std::move(sides[1]));
    nodes_.push_back(Node{-1, slot});
    nodes_.push_back(Node{-1, new_slot});
    for (int side = 0; side < 2; ++side) {
      depth_.push_back(depth_[node] + 1);
      parent_.push_back(node);
    }
    nodes_[node] = Node{bit, first_child};
    ++num_leaves_;
    pending.push_back(first_child + 1);
    pending.push_back(first_child);
  }
}

std::size_t HbstTree::MemoryBytes() const {
  std::size_t bytes = nodes_.capacity() * sizeof(Node) + (depth_.capacity() + parent_.capacity()) * sizeof(std::uint32_t) +
                      leaves_.capacity() * sizeof(Leaf) + (touched_.capacity() + scratch_leaves_.capacity()) * sizeof(std::uint32_t);
  bytes += scratch_descriptors_.capacity() * sizeof(Descriptor256);
  for (const Leaf& l : leaves_) bytes += l.capacity() * sizeof(Entry);
  return bytes;
}

}  // namespace loopdetect::internal
