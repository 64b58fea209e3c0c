// The HBST tree itself (internal; the PlaceIndex wrapper is hbst_index.cc). Exposed for tests:
// the split-bit choice, the node layout and the leaves' contents.
#pragma once

#include <bitset>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "loopdetect/database.h"
#include "loopdetect/descriptor.h"
#include "loopdetect/hbst_index.h"

namespace loopdetect::internal {

// The bit HBST splits `count` descriptors on: among the bits not in `used` (those tested on the
// path from the root), the one whose mean (fraction of descriptors with it set) is closest to
// 0.5, ties to the lowest bit index. -1 when no bit has |mean - 0.5| <= `tolerance` or when every
// candidate would leave one side empty (all descriptors agree on it).
int ChooseSplitBit(const Descriptor256* descriptors, std::size_t count, const std::bitset<Descriptor256::kBits>& used,
                   double tolerance);

class HbstTree {
 public:
  static constexpr std::uint32_t kNone = 0xffffffffu;

  // Options must have passed Check().
  explicit HbstTree(const HbstOptions& options);

  // Inserts the descriptors of `frame` (feature i = descriptors[i]) into the leaves they descend
  // to, then splits every leaf that outgrew max_leaf_size, recursively. The tree after a sequence
  // of AddFrame calls depends only on that sequence of descriptors.
  void AddFrame(FrameId frame, const Descriptor256* descriptors, std::size_t count);

  // The leaf `d` descends to from `node`, which must be on its path (node 0, the root, always is).
  // A node stays on a descriptor's path for ever (the tree only grows by splitting leaves), so a
  // leaf found before an Add is a valid start after it.
  std::uint32_t Descend(const Descriptor256& d, std::uint32_t node = 0) const {
    while (nodes_[node].bit >= 0) node = nodes_[node].index + static_cast<std::uint32_t>(d.Bit(nodes_[node].bit));
    return node;
  }
  // Descend() of each descriptor from the root into `leaves`, several descriptors in lockstep so
  // that their node loads (cache misses in a large tree) overlap.
  void DescendAll(const Descriptor256* descriptors, std::size_t count, std::uint32_t* leaves) const;

  // Node layout. A leaf has bit() == -1 and no children.
  std::size_t num_nodes() const { return nodes_.size(); }
  std::size_t num_leaves() const { return num_leaves_; }
  bool is_leaf(std::uint32_t node) const { return nodes_[node].bit < 0; }
  int bit(std::uint32_t node) const { return nodes_[node].bit; }
  int depth(std::uint32_t node) const { return static_cast<int>(depth_[node]); }
  std::uint32_t child(std::uint32_t node, int side) const {
    return is_leaf(node) ? kNone : nodes_[node].index + static_cast<std::uint32_t>(side);
  }
  std::uint32_t parent(std::uint32_t node) const { return parent_[node]; }

  // A leaf's entries, in insertion order.
  struct Entry {
    Descriptor256 descriptor;
    FrameId frame;
    std::uint32_t feature;  // index of the descriptor in its frame
  };
  struct LeafView {
    const Entry* entries;
    std::size_t size;
  };
  LeafView leaf(std::uint32_t node) const {
    const std::vector<Entry>& l = leaves_[nodes_[node].index];
    return {l.data(), l.size()};
  }

  std::size_t MemoryBytes() const;

 private:
  // Hot part of a node, 8 bytes so that the upper levels stay in cache during descents.
  struct Node {
    std::int32_t bit = -1;     // tested bit; -1 for a leaf
    std::uint32_t index = 0;   // inner: child 0 (child 1 is index + 1); leaf: slot in leaves_
  };
  // One array per leaf, entries interleaved: a query touches one allocation per leaf and scans it
  // in order.
  using Leaf = std::vector<Entry>;

  // Splits `node` if it is a leaf over max_leaf_size that a bit splits evenly enough, then its
  // children in turn.
  void SplitRecursively(std::uint32_t node);

  HbstOptions options_;
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> depth_;   // per node, root = 0
  std::vector<std::uint32_t> parent_;  // per node, kNone for the root
  std::vector<Leaf> leaves_;  // slots; an inner node's former slot is reused by its child 0
  std::size_t num_leaves_ = 0;
  std::vector<std::uint32_t> touched_;  // AddFrame scratch: leaves that received descriptors
  std::vector<std::uint32_t> scratch_leaves_;  // AddFrame scratch: leaf of each descriptor
  std::vector<Descriptor256> scratch_descriptors_;  // split scratch: the leaf's descriptors
};

}  // namespace loopdetect::internal
