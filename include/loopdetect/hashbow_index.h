// HashBoW: a bag of words whose words are hash codes of selected descriptor bits. A descriptor's
// word in one hash table is the number whose bit j is the descriptor's bit positions[j]; random
// positions need no training, trained positions maximise the entropy of the codes on training
// descriptors. Words are weighted (TF-IDF with the IDF of the frames added so far) and scored
// like the vocabulary tree's, through an inverted index keyed by code.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "loopdetect/descriptor.h"
#include "loopdetect/place_index.h"
#include "loopdetect/scoring.h"

namespace loopdetect {

enum class HashBowBitSelection { kRandom, kTrained };

std::string ToString(HashBowBitSelection selection);  // "random", "trained"
// Case-insensitive; InvalidArgumentError listing the valid names.
HashBowBitSelection ParseHashBowBitSelection(const std::string& name);

// The selected bit positions of every hash table.
struct HashBowBits {
  // Bits per table (= code length), 4..24.
  int bits_per_table = 0;
  // Table t uses positions[t * bits_per_table .. (t + 1) * bits_per_table): descriptor bit
  // indices 0..255, distinct within a table; code bit j = descriptor bit positions[j].
  std::vector<std::uint16_t> positions;

  int num_tables() const { return bits_per_table > 0 ? static_cast<int>(positions.size()) / bits_per_table : 0; }
  // Hash64 of bits_per_table and the positions (the index's Description records it).
  std::uint64_t checksum() const;
  // InvalidArgumentError (prefixed with `what`) unless bits_per_table is in 4..24, the positions
  // fill 1..8 whole tables and each table's positions are distinct and < 256.
  void Check(const std::string& what) const;

  friend bool operator==(const HashBowBits& a, const HashBowBits& b) {
    return a.bits_per_table == b.bits_per_table && a.positions == b.positions;
  }
  friend bool operator!=(const HashBowBits& a, const HashBowBits& b) { return !(a == b); }
};

struct HashBowOptions {
  // Code length per hash table, bits (4..24): 2^bits possible words per table. Fewer bits merge
  // more unrelated descriptors into a word and lengthen the postings a query walks; more bits
  // split one physical point whose descriptors differ in a selected bit (ORB bits flip between
  // views). UKBench-56 (1 random table, L1 tf-idf, mean of 5 seeds): mAP 0.79 / 0.77 / 0.82 /
  // 0.83 / 0.82 / 0.81 / 0.80 at 8 / 10 / 12 / 14 / 16 / 20 / 24 bits. The data/kitti_demo
  // sequence (61 revisits; top-1 within 8 m, 3 seeds): 69 / 81 / 84 / 87 % at 12 / 16 / 20 / 24
  // bits (the tree, trained on that sequence: 95 %). Default 20 (with 2 tables) from the dev
  // renders (KITTI 06 + 07, loops at precision 1.0 over alpha 0.1-0.5): 265 true loops against
  // 250 for 16 x 1 (README "Place-recognition methods"); 16 x 1 is the cheapest (flat arrays).
  int bits = 20;
  // Random bits need no training. Bits trained (TrainHashBowBits) on the data/kitti_demo frames,
  // another domain, gave UKBench-56 mAP 0.85 against 0.82 for random at 16 bits x 1 table and
  // 0.93 against 0.91 at 16 x 4, but 0.77 against 0.81 at 20 x 1 and 0.74 against 0.80 at 24 x 1.
  HashBowBitSelection bit_selection = HashBowBitSelection::kRandom;
  // Seed of the random bit positions (kRandom); same seed -> same positions on every platform.
  std::uint64_t seed = 0;
  // File written by SaveHashBowBits (kTrained; MakeHashBowIndex(options) loads it). Its bits per
  // table and table count must equal `bits` and `num_tables`.
  std::string bits_file;
  // Independent hash tables (1..8), each with its own bit positions; a descriptor adds one word
  // per table, so a point whose descriptors differ in a selected bit of one table can still share
  // the word of another. Buys recall: UKBench-56 mAP at 16 bits 0.82 / 0.88 / 0.91 / 0.93 with
  // 1 / 2 / 4 / 8 tables (the vocabulary tree of data/kitti_demo: 0.88); kitti_demo top-1 at
  // 16 bits 81 / 86 / 91 % with 1 / 2 / 4 tables, at 20 bits 84 / 92 / 94 %. Costs num_tables
  // times the postings, memory, add and query time (20 x 2 at 20k frames: query 1.9x, add 5x,
  // memory 2x the vocabulary tree's; `loopdetect bench index`).
  int num_tables = 2;
  // Similarity of two weighted code histograms (any ScoringType; same semantics as the tree's).
  // UKBench-56 mAP at 12 bits, tf-idf: L1 0.82, L2 and dot product 0.80, chi-square 0.80,
  // Bhattacharyya 0.78.
  ScoringType scoring = ScoringType::kL1;
  // DBoW2's weightings: tf-idf (term frequency x idf), tf, idf (idf once per word), binary (1).
  // The IDF of a word is log((1 + N) / (1 + n)) + 1 with N frames added and n of them holding
  // the word: positive for every word, 1 for all words of the first frame. Queries and added
  // frames alike are weighted with the IDF of the frames added so far (an added frame's weights
  // change as frames are added; Add keeps each frame's norm current at the cost of a pass over
  // its words' postings). Weighting each frame once, with the IDF of the frames before it, lost
  // 0.02-0.05 mAP on UKBench-56; tf-idf then beats tf by 0.01-0.02 (tools/bench/hashbow_README.md).
  WeightingType weighting = WeightingType::kTfIdf;
  // Direct index: features are grouped by the first `group_bits` selected bits of table 0
  // (code bits 0..group_bits-1), 0..bits; 0 = one group (verification compares all features).
  // More bits = fewer comparisons but more true matches lost to a flipped bit, while the ratio
  // test, run within the group, passes more. On 42 same-object UKBench pairs (985 ORB features
  // each, default verification: ratio 0.6, 50 bits, 12 inliers; 3 seeds) direct-index matching
  // at 2 / 4 / 6 / 8 / 10 bits kept 78 / 63 / 51 / 41 / 34 % of the exhaustive matches for
  // 26 / 7.2 / 2.1 / 0.75 / 0.31 % of the comparisons, verified 30.7 / 31.3 / 33.3 / 33.3 / 33.0
  // pairs (exhaustive: 28; the tree's direct index 2 or 3 levels up: 33) with 91 / 86 / 79 / 70 /
  // 60 inliers (exhaustive 93, tree 63 / 79); 42 different-object pairs: none verified at any
  // setting. 6: the most verified pairs, the inliers of the tree 3 levels up, 2 % of the work.
  int group_bits = 6;

  // Throws InvalidArgumentError listing every out-of-range field.
  void Check() const;
};

// Code of `d` under `bits` positions: bit j of the result is d.Bit(positions[j]).
inline std::uint32_t HashBowCode(const Descriptor256& d, const std::uint16_t* positions, int bits) {
  std::uint32_t code = 0;
  for (int j = 0; j < bits; ++j) code |= static_cast<std::uint32_t>((d.words[positions[j] >> 6] >> (positions[j] & 63)) & 1u) << j;
  return code;
}

// `num_tables` tables of `bits` distinct positions each, drawn uniformly with `seed`.
HashBowBits RandomHashBowBits(int bits, int num_tables, std::uint64_t seed);

// Greedy entropy maximisation: each table starts empty and repeatedly adds the position that most
// increases the entropy of the code distribution over `training` (ties: the lowest position).
// Table t > 0 picks among positions unused by earlier tables, so tables are independent bit sets
// (bits * num_tables <= 256). InvalidArgumentError on empty training or bad sizes.
HashBowBits TrainHashBowBits(const std::vector<Descriptor256>& training, int bits, int num_tables = 1);

// Binary file: magic "LDHBITS\x1a", version, bits per table, table count, positions, checksum.
// Written atomically (IoError on failure). Load: IoError when it cannot be read, FormatError
// naming the file when it is not a bits file, truncated, corrupt or holds invalid positions.
void SaveHashBowBits(const HashBowBits& bits, const std::string& path);
HashBowBits LoadHashBowBits(const std::string& path);

// The index with random positions (kRandom) or those of options.bits_file (kTrained).
// InvalidArgumentError on bad options; IoError / FormatError from the bits file.
std::unique_ptr<PlaceIndex> MakeHashBowIndex(const HashBowOptions& options);
// The index with the given positions (options.bit_selection must be kTrained; `bits` must match
// options.bits and options.num_tables; options.bits_file is ignored).
std::unique_ptr<PlaceIndex> MakeHashBowIndex(const HashBowOptions& options, const HashBowBits& bits);

}  // namespace loopdetect
