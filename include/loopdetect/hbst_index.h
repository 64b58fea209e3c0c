// HBST (Schlegel and Grisetti, "HBST: A Hamming Distance Embedding Binary Search Tree for
// Feature-Based Visual Place Recognition", RA-L 2018) as a PlaceIndex: a binary search tree over
// the 256-bit descriptors themselves, grown online as frames are added (no training). Inner nodes
// test one descriptor bit; leaves hold the descriptors with their frame and feature index. A query
// descriptor descends to one leaf and matches that leaf's descriptors within a Hamming threshold;
// matches vote for frames.
//
// Scores (Query, Score, ScoreAdded) are the fraction of the query's descriptors that have at
// least one match in the other frame, in [0, 1]. A match is a pair of descriptors within
// max_distance that descend to the same leaf of the tree as it is at the time of the call, i.e.
// exactly the pairs HBST compares; Groups() and IndexedFrame::groups use the same leaves, so the
// direct-index verification compares exactly these pairs too. Score(a, b) is not symmetric (it
// counts a's descriptors). Queries start each descent at the leaf the frame's groups name (a
// node stays on a descriptor's path as leaves split), so describe again after Deserialize.
// Serialize's body holds the Description, the frames' descriptors and nothing else: Deserialize
// replays the adds, which rebuilds the identical tree.
#pragma once

#include <memory>

#include "loopdetect/place_index.h"

namespace loopdetect {

// Defaults from tools/bench/hbst_measure.cc on ORB (1000 features) of 20k warped views of 126
// real photos: leaf 100 finds 37 % of the true nearest neighbours within 25 bits at 5k frames
// (50: 34 %, 200: 40 %, 400: 44 %) at ~1.1 ms per 1000-descriptor query; the balance tolerance
// and the depth limit never bound on ORB (mean leaf depth 13..19). Of nearest-neighbour matches
// within 25 bits between views of one image 94 % are correct (by the known warp), 84 % within 50.
struct HbstOptions {
  // A leaf holding more descriptors than this is split (when a bit that splits it evenly enough
  // exists and max_depth allows), descriptors (>= 1). Smaller: faster queries, fewer true
  // neighbours found (a neighbour differing in a tested bit lands in the other leaf).
  int max_leaf_size = 100;
  // Two descriptors match when their Hamming distance is at most this, bits (0..256).
  int max_distance = 25;
  // Leaves at this depth (root = 0) are never split, levels (0..256; 256 = unlimited since every
  // level tests a new bit).
  int max_depth = 50;
  // A leaf is split on its most balanced unused bit b only when |mean(b) - 0.5| <= this, where
  // mean(b) is the fraction of the leaf's descriptors with bit b set (0..0.5, a fraction). 0.1
  // means the smaller side gets at least 40 % of the descriptors; 0.5 allows any split that puts
  // at least one descriptor on each side. A split never leaves a side empty.
  double split_balance_tolerance = 0.1;

  // Throws InvalidArgumentError listing every out-of-range field.
  void Check() const;
};

// Throws InvalidArgumentError (options.Check()).
std::unique_ptr<PlaceIndex> MakeHbstIndex(const HbstOptions& options = {});

}  // namespace loopdetect
