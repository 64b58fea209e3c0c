#include "loopdetect/index/hbst_tree.h"

#include <algorithm>
#include <array>
#include <cstdlib>

namespace loopdetect::internal {

int ChooseSplitBit(const Descriptor256* descriptors, std::size_t count, const std::bitset<Descriptor256::kBits>& used,
                   double tolerance) {
  if (count < 2) return -1;
  std::array<std::uint32_t, Descriptor256::kBits> ones{};
  for (std::size_t i = 0; i < count; ++i) {
    for (int w = 0; w < 4; ++w) {
      std::uint64_t bits = descriptors[i].words[w];
      while (bits != 0) {
        ones[w * 64 + __builtin_ctzll(bits)]++;
        bits &= bits - 1;
      }
    }
  }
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
  nodes_.push_back(Node{});
  nodes_[0].leaf = 0;
  leaves_.emplace_back();
  num_leaves_ = 1;
}

void HbstTree::AddFrame(FrameId frame, const Descriptor256* descriptors, std::size_t count) {
  touched_.clear();
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t node = Descend(descriptors[i]);
    Leaf& l = leaves_[nodes_[node].leaf];
    l.descriptors.push_back(descriptors[i]);
    l.frames.push_back(frame);
    l.features.push_back(static_cast<std::uint32_t>(i));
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
    const std::uint32_t slot = nodes_[node].leaf;
    if (leaves_[slot].descriptors.size() <= static_cast<std::size_t>(options_.max_leaf_size)) continue;
    if (nodes_[node].depth >= static_cast<std::uint32_t>(options_.max_depth)) continue;
    std::bitset<Descriptor256::kBits> used;
    for (std::uint32_t n = nodes_[node].parent; n != kNone; n = nodes_[n].parent) used.set(nodes_[n].bit);
    const Leaf& full = leaves_[slot];
    const int bit = ChooseSplitBit(full.descriptors.data(), full.descriptors.size(), used, options_.split_balance_tolerance);
    if (bit < 0) continue;

    Leaf sides[2];
    for (std::size_t i = 0; i < full.descriptors.size(); ++i) {
      Leaf& s = sides[full.descriptors[i].Bit(bit)];
      s.descriptors.push_back(full.descriptors[i]);
      s.frames.push_back(full.frames[i]);
      s.features.push_back(full.features[i]);
    }
    const auto first_child = static_cast<std::uint32_t>(nodes_.size());
    for (int side = 0; side < 2; ++side) {
      Node child;
      child.depth = nodes_[node].depth + 1;
      child.parent = node;
      if (side == 0) {
        child.leaf = slot;
      } else {
        child.leaf = static_cast<std::uint32_t>(leaves_.size());
        leaves_.emplace_back();  // may reallocate leaves_: `full` is not used after this
      }
      nodes_.push_back(child);
    }
    leaves_[slot] = std::move(sides[0]);
    leaves_.back() = std::move(sides[1]);
    Node& inner = nodes_[node];
    inner.bit = bit;
    inner.leaf = kNone;
    inner.child[0] = first_child;
    inner.child[1] = first_child + 1;
    ++num_leaves_;
    pending.push_back(first_child + 1);
    pending.push_back(first_child);
  }
}

std::size_t HbstTree::MemoryBytes() const {
  std::size_t bytes = nodes_.capacity() * sizeof(Node) + leaves_.capacity() * sizeof(Leaf) + touched_.capacity() * sizeof(std::uint32_t);
  for (const Leaf& l : leaves_)
    bytes += l.descriptors.capacity() * sizeof(Descriptor256) + l.frames.capacity() * sizeof(FrameId) +
             l.features.capacity() * sizeof(std::uint32_t);
  return bytes;
}

}  // namespace loopdetect::internal
