// Internal access to Vocabulary's flat arrays for the file readers and the trainer.
#pragma once

#include <cstdint>
#include <string>

#include "loopdetect/vocabulary.h"

namespace loopdetect {

class VocabularyAccess {
 public:
  static int& branching(Vocabulary& v) { return v.branching_; }
  static int& levels(Vocabulary& v) { return v.levels_; }
  static WeightingType& weighting(Vocabulary& v) { return v.weighting_; }
  static ScoringType& scoring(Vocabulary& v) { return v.scoring_; }
  static std::vector<Descriptor256>& descriptors(Vocabulary& v) { return v.descriptors_; }
  static std::vector<NodeId>& parent(Vocabulary& v) { return v.parent_; }
  static std::vector<NodeId>& first_child(Vocabulary& v) { return v.first_child_; }
  static std::vector<std::uint16_t>& child_count(Vocabulary& v) { return v.child_count_; }
  static std::vector<WordId>& node_word(Vocabulary& v) { return v.node_word_; }
  static std::vector<NodeId>& word_node(Vocabulary& v) { return v.word_node_; }
  static std::vector<double>& word_weight(Vocabulary& v) { return v.word_weight_; }
  // Checks the breadth-first layout (children contiguous and after their parent, parent links
  // consistent, words bijective with leaves) and derives depths and the checksum. FormatError
  // prefixed with `source` when the arrays are inconsistent.
  static void Validate(Vocabulary& v, const std::string& source);
};

}  // namespace loopdetect

namespace loopdetect::internal {

// Format readers and writers (one file each in loopdetect/vocabulary/).
Vocabulary ReadBinaryVocabulary(const std::string& path);

// What the header of a binary vocabulary (.ldv) says, read without the payload: checked against
// itself and the file size (the checks ReadBinaryVocabulary makes before allocating), the
// checksum read but NOT verified and the tree not validated: for `loopdetect vocab info`, which
// on a 1M-word file would otherwise spend most of its time hashing 63 MB.
struct BinaryVocabularyHeader {
  int version = 0;
  int branching = 0;
  int levels = 0;
  WeightingType weighting = WeightingType::kTfIdf;
  ScoringType scoring = ScoringType::kL1;
  std::uint64_t num_nodes = 0;
  std::uint64_t num_words = 0;
  std::uint64_t stored_checksum = 0;  // the trailer: Hash64 of header + payload, as stored
};
// IoError when the file cannot be opened, FormatError naming it when the header is bad.
BinaryVocabularyHeader ReadBinaryVocabularyHeader(const std::string& path);
void WriteBinaryVocabulary(const Vocabulary& vocabulary, const std::string& path);
Vocabulary ReadOrbVocText(const std::string& path);
void WriteOrbVocText(const Vocabulary& vocabulary, const std::string& path);
Vocabulary ReadDbow2Yaml(const std::string& path);
void WriteDbow2Yaml(const Vocabulary& vocabulary, const std::string& path);

// A complete k-ary tree of depth L (every leaf at depth L, k^L words) with pseudo-random
// descriptors and weights, the same for the same arguments: a stand-in for a trained vocabulary in
// benchmarks and tests (k = 10, L = 6 is the shape of ORB-SLAM's ORBvoc.txt: 1,111,111 nodes). Each
// child's descriptor is its parent's with about a quarter of the bits flipped, so that walks are
// coherent as in a trained tree; word weights are in [0.5, 10) (IDF-like), TF-IDF / L1.
// InvalidArgumentError unless 2 <= k <= 255, 1 <= L <= 16 and the tree has at most 2^26 nodes.
Vocabulary MakeSyntheticVocabulary(int k, int L, std::uint64_t seed);

// The first bytes of our binary format.
extern const char kVocabularyMagic[8];

}  // namespace loopdetect::internal
