// Hierarchical k-means vocabulary over 256-bit binary descriptors (DBoW2 semantics), stored as
// flat arrays in breadth-first order so that the children of a node are contiguous and a
// descriptor's walk to its word touches k descriptors per level and chases no pointer.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/descriptor.h"
#include "loopdetect/scoring.h"

namespace loopdetect {

constexpr WordId kNoWord = std::numeric_limits<WordId>::max();

struct VocabularyTrainOptions {
  // Branching factor k: children per node (2..255).
  int branching = 10;
  // Depth L: levels below the root (1..16). k^L bounds the number of words.
  int levels = 6;
  WeightingType weighting = WeightingType::kTfIdf;
  ScoringType scoring = ScoringType::kL1;
  // Seed of the k-means++ seeding; same descriptors + options + seed -> identical vocabulary,
  // whatever the thread count.
  std::uint64_t seed = 0;
  // Cap on Lloyd iterations per node. DBoW2 iterates until no assignment changes; with binary
  // descriptors that can take hundreds of rounds for a vanishing gain, so we stop earlier.
  int max_iterations = 30;
  // Worker threads; 0 = std::thread::hardware_concurrency().
  int num_threads = 0;

  void Check() const;  // InvalidArgumentError listing every out-of-range field
};

// Called during training with (nodes clustered so far, an estimate of the total); may be called
// from worker threads, never concurrently.
using TrainProgress = std::function<void(std::size_t done, std::size_t total)>;

// One node as importers describe a tree: any order, parents by index into the same list.
struct VocabularyNodeRecord {
  std::int64_t parent = -1;    // index of the parent record; -1 only for the root
  Descriptor256 descriptor;    // cluster centre (unused for the root)
  double weight = 0.0;         // word weight (IDF or 1); ignored for internal nodes
  std::int64_t word_id = -1;   // >= 0 exactly for leaves; leaves' ids must be 0..W-1
};

class Vocabulary {
 public:
  Vocabulary() = default;

  // Trains on descriptors grouped per training image (the grouping gives the IDF weights:
  // log(number of images / number of images in which the word occurs)).
  static Vocabulary Train(const std::vector<std::vector<Descriptor256>>& images,
                          const VocabularyTrainOptions& options, const TrainProgress& progress = {});

  // Builds a vocabulary from an explicit tree (importers use this). Validates the tree: one root,
  // parents in range, no cycles, every leaf has a distinct word id in 0..W-1, no internal node
  // has a word; FormatError (prefixed with `source`) otherwise.
  static Vocabulary FromNodes(int branching, int levels, WeightingType weighting, ScoringType scoring,
                              const std::vector<VocabularyNodeRecord>& records, const std::string& source);

  // Loads any supported format, detected from the content: our binary format (by its magic),
  // DBoW2 .yml / .yml.gz, ORB-SLAM ORBvoc .txt. IoError / FormatError naming the file.
  static Vocabulary Load(const std::string& path);
  // Writes the format chosen by the extension: .ldv = binary (see vocabulary_io.h), .txt = ORBvoc
  // text, .yml / .yml.gz = DBoW2. Atomic: written to a temporary file, then renamed.
  void Save(const std::string& path) const;

  // --- transform -------------------------------------------------------------------------
  // Word of one descriptor and, when `node_at_level` is given, the node its walk passes at depth
  // max(1, levels() - levels_up) (DBoW2's direct-index level; the word itself when the walk ends
  // above that depth).
  WordId TransformOne(const Descriptor256& d, int levels_up = 0, NodeId* node_at_level = nullptr) const;
  // Weighted, normalised bag of words (DBoW2 semantics for each weighting).
  BowVector Transform(const std::vector<Descriptor256>& descriptors) const;
  // Bag of words plus the direct index at `levels_up` levels above the leaves.
  void Transform(const std::vector<Descriptor256>& descriptors, int levels_up, BowVector* bow,
                 FeatureVector* direct_index) const;
  double Score(const BowVector& a, const BowVector& b) const { return loopdetect::Score(scoring_, a, b); }

  // --- description ---------------------------------------------------------------------
  bool empty() const { return descriptors_.empty(); }
  int branching() const { return branching_; }
  int levels() const { return levels_; }
  WeightingType weighting() const { return weighting_; }
  ScoringType scoring() const { return scoring_; }
  void set_scoring(ScoringType scoring) { scoring_ = scoring; }
  std::size_t num_nodes() const { return descriptors_.size(); }
  std::size_t num_words() const { return word_node_.size(); }
  // Content hash (tree, weights, types); a database records it to refuse another vocabulary.
  std::uint64_t checksum() const { return checksum_; }

  // --- flat tree access (node 0 is the root; nodes are breadth-first) ----------------------
  const Descriptor256& node_descriptor(NodeId n) const { return descriptors_[n]; }
  NodeId parent(NodeId n) const { return parent_[n]; }
  NodeId first_child(NodeId n) const { return first_child_[n]; }
  int num_children(NodeId n) const { return child_count_[n]; }
  int depth(NodeId n) const { return depth_[n]; }
  bool is_leaf(NodeId n) const { return child_count_[n] == 0; }
  WordId word_of_node(NodeId n) const { return node_word_[n]; }
  NodeId node_of_word(WordId w) const { return word_node_[w]; }
  double word_weight(WordId w) const { return word_weight_[w]; }

  friend bool operator==(const Vocabulary& a, const Vocabulary& b);

 private:
  friend class VocabularyAccess;  // file readers/writers in loopdetect/vocabulary/
  void WalkBatch(const Descriptor256* descriptors, std::size_t count, int levels_up, WordId* words,
                 NodeId* nodes_at_level) const;

  int branching_ = 0;
  int levels_ = 0;
  WeightingType weighting_ = WeightingType::kTfIdf;
  ScoringType scoring_ = ScoringType::kL1;
  // Per node, breadth-first; children of n are first_child_[n] .. first_child_[n]+child_count_[n]-1.
  std::vector<Descriptor256> descriptors_;
  std::vector<NodeId> parent_;
  std::vector<NodeId> first_child_;
  std::vector<std::uint16_t> child_count_;
  std::vector<std::uint8_t> depth_;
  std::vector<WordId> node_word_;  // kNoWord for internal nodes
  // Per word.
  std::vector<NodeId> word_node_;
  std::vector<double> word_weight_;
  std::uint64_t checksum_ = 0;
};

}  // namespace loopdetect
