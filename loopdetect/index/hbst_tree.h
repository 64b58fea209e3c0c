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
  // of AddFrame calls depends only on that sequence.
  void AddFrame(FrameId frame, const Descriptor256* descriptors, std::size_t count);

  // The leaf `d` descends to (node 0 is the root).
  std::uint32_t Descend(const Descriptor256& d) const {
    std::uint32_t n = 0;
    while (nodes_[n].bit >= 0) n = nodes_[n].child[d.Bit(nodes_[n].bit)];
    return n;
  }

  // Node layout. A leaf has bit() == -1 and no children.
  std::size_t num_nodes() const { return nodes_.size(); }
  std::size_t num_leaves() const { return num_leaves_; }
  bool is_leaf(std::uint32_t node) const { return nodes_[node].bit < 0; }
  int bit(std::uint32_t node) const { return nodes_[node].bit; }
  int depth(std::uint32_t node) const { return static_cast<int>(nodes_[node].depth); }
  std::uint32_t child(std::uint32_t node, int side) const { return nodes_[node].child[side]; }
  std::uint32_t parent(std::uint32_t node) const { return nodes_[node].parent; }

  // A leaf's entries, in insertion order: descriptor, frame id and feature index in its frame.
  struct LeafView {
    const Descriptor256* descriptors;
    const FrameId* frames;
    const std::uint32_t* features;
    std::size_t size;
  };
  LeafView leaf(std::uint32_t node) const {
    const Leaf& l = leaves_[nodes_[node].leaf];
    return {l.descriptors.data(), l.frames.data(), l.features.data(), l.descriptors.size()};
  }

  std::size_t MemoryBytes() const;

 private:
  struct Node {
    std::int32_t bit = -1;  // tested bit; -1 for a leaf
    std::uint32_t depth = 0;
    std::uint32_t child[2] = {kNone, kNone};  // child[b]: descriptors with the bit == b
    std::uint32_t parent = kNone;
    std::uint32_t leaf = kNone;  // slot in leaves_ (leaves only)
  };
  // Struct of arrays so that matching scans contiguous descriptors.
  struct Leaf {
    std::vector<Descriptor256> descriptors;
    std::vector<FrameId> frames;
    std::vector<std::uint32_t> features;
  };

  // Splits `node` if it is a leaf over max_leaf_size that a bit splits evenly enough, then its
  // children in turn.
  void SplitRecursively(std::uint32_t node);

  HbstOptions options_;
  std::vector<Node> nodes_;
  std::vector<Leaf> leaves_;  // slots; an inner node's former slot is reused by its child 0
  std::size_t num_leaves_ = 0;
  std::vector<std::uint32_t> touched_;  // AddFrame scratch: leaves that received descriptors
};

}  // namespace loopdetect::internal
