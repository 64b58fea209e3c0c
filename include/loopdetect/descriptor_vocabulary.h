// A hierarchical k-means vocabulary for descriptors of any kind (descriptor_set.h): binary rows
// of any width with Hamming distance and k-majority centres (as DBoW2 does for ORB), float rows
// with L2 distance and mean centres. Words are the leaves; bag-of-words vectors are the existing
// BowVector with the existing weightings and scorings (scoring.h). The Descriptor256 Vocabulary
// (vocabulary.h) stays the ORB fast path; this one serves BRISK, AKAZE, SIFT and learned features.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/database.h"
#include "loopdetect/descriptor_set.h"
#include "loopdetect/scoring.h"

namespace loopdetect {
namespace internal {
class BinaryWriter;
}  // namespace internal

struct DescriptorVocabularyOptions {
  // Children per node (>= 2) and levels below the root (>= 1): up to branching^levels words.
  int branching = 10;
  int levels = 4;
  // Seed of the k-means++ initialisations (each node derives its own from it and its index).
  std::uint64_t seed = 0;
  // Lloyd iterations per node at most (>= 1); a node stops earlier when no assignment changes.
  int max_iterations = 10;
  // Rows per mini-batch of Sculley's mini-batch k-means (WWW 2010), 0 = Lloyd's iterations over
  // every row. With it a node seeds k-means++ on a sample of max(3 k, mini_batch_size) rows,
  // then takes `mini_batch_iterations` batches drawn with replacement, moving each row's nearest
  // centre towards it by 1 / (rows that centre has seen) (binary rows: per-bit frequencies,
  // thresholded at 1/2 as the k-majority rule), then partitions every row once. A Lloyd pass
  // costs rows x k distances, so this pays when rows x k is large: a flat vocabulary (levels 1)
  // with thousands of words.
  int mini_batch_size = 0;
  // Mini-batches per node (>= 1) when mini_batch_size > 0.
  int mini_batch_iterations = 100;
  WeightingType weighting = WeightingType::kTfIdf;
  ScoringType scoring = ScoringType::kL1;

  void Check() const;  // InvalidArgumentError listing every bad field
};

class DescriptorVocabulary {
 public:
  DescriptorVocabulary() = default;

  // Trains on every row of `images` (one DescriptorSet per training image, all of one kind and
  // width; InvalidArgumentError naming both kinds otherwise, or when there is no row). The IDF
  // of a word is log(images / images containing it). Deterministic for a seed.
  static DescriptorVocabulary Train(const std::vector<DescriptorSet>& images, const DescriptorVocabularyOptions& options);

  // The word of one row (greedy descent, nearest child at each level; ties: lower child index).
  WordId Quantize(const std::uint8_t* binary_row) const;
  WordId Quantize(const float* float_row) const;
  // Bag of words of a set: each row adds its word's weight (tf-idf: the IDF, tf: 1, ...), words of
  // weight 0 dropped, then normalised as the scoring requires. InvalidArgumentError naming both
  // kinds when the set's kind or width is not the vocabulary's.
  BowVector Transform(const DescriptorSet& descriptors) const;
  // The bag of words of a frame's features (as above) and its direct index for verification: each
  // row under its node `levels_up` levels above the words (the node at depth levels() - levels_up
  // on the row's path, or its leaf when that is shallower; 0 = the words), as Vocabulary's
  // Transform does for ORB; a row whose word weighs 0 is in neither. InvalidArgumentError for
  // another kind or levels_up outside 0 .. levels() - 1.
  void Transform(const Features& features, int levels_up, BowVector* bow, FeatureVector* direct_index) const;

  DescriptorKind kind() const { return kind_; }
  int width() const { return width_; }
  bool binary() const { return IsBinary(kind_); }
  std::size_t num_words() const { return word_node_.size(); }
  std::size_t num_nodes() const { return first_child_.size(); }
  int branching() const { return branching_; }
  int levels() const { return levels_; }
  ScoringType scoring() const { return scoring_; }
  WeightingType weighting() const { return weighting_; }
  double idf(WordId word) const { return idf_[word]; }
  // Centre of a node (not the root): row_bytes() bytes or width() floats.
  const std::uint8_t* binary_centre(NodeId node) const;
  const float* float_centre(NodeId node) const;
  // "brisk (512-bit binary), k=10, L=4, 8123 words, tf-idf, l1".
  std::string Description() const;

  // File "LDKV" version 1: kind, width, branching, levels, weighting, scoring, the tree, the
  // centres, the IDFs, then a checksum of all of it. Written atomically. Load: FormatError naming
  // the file for a bad magic, version, size or checksum.
  void Save(const std::string& path) const;
  static DescriptorVocabulary Load(const std::string& path);
  // The file's checksum (of everything before it): what saved detectors record of the vocabulary.
  std::uint64_t checksum() const;

  // Throws InvalidArgumentError naming both kinds unless `kind` / `width` are the vocabulary's.
  void CheckKind(DescriptorKind kind, int width) const;

 private:
  DescriptorKind kind_ = DescriptorKind::kLearned;
  int width_ = 0;
  int branching_ = 0;
  int levels_ = 0;
  WeightingType weighting_ = WeightingType::kTfIdf;
  ScoringType scoring_ = ScoringType::kL1;
  // Tree, flat: node 0 is the root; children of node n are first_child_[n] ..
  // first_child_[n] + num_children_[n] - 1; a leaf has no children and word_of_node_ >= 0.
  std::vector<std::uint32_t> first_child_;
  std::vector<std::uint32_t> num_children_;
  std::vector<std::int64_t> word_of_node_;
  std::vector<NodeId> word_node_;          // per word, its leaf
  std::vector<std::uint8_t> bytes_;        // per node, its binary centre (root: zeros)
  std::vector<float> floats_;              // per node, its float centre (root: zeros)
  std::vector<double> idf_;                // per word
  // Greedy descent to a word; the node at depth target_depth on the way (if reached) goes to
  // *node_at_depth.
  template <typename Row, typename Distance>
  WordId Descend(Row row, Distance distance, int target_depth, NodeId* node_at_depth) const;
  void Serialize(internal::BinaryWriter* out) const;
  template <typename BinaryRow, typename FloatRow>
  void TransformRows(std::size_t rows, BinaryRow binary_row, FloatRow float_row, int levels_up, BowVector* bow, FeatureVector* direct_index) const;
  friend class DescriptorVocabularyTrainer;
};

// Inverted index over bags of words of one DescriptorVocabulary: word -> postings (frame,
// weight). A query adds each shared word's term of the vocabulary's scoring to the frame's
// accumulator (as the ORB Database does; its cost is the postings of the query's words) and keeps
// the best frames.
class DescriptorDatabase {
 public:
  explicit DescriptorDatabase(ScoringType scoring) : scoring_(scoring) {}
  FrameId Add(const BowVector& bow);
  // The `max_results` best frames with id <= max_frame sharing a word with `bow` (score > 0),
  // best first, ties: lower frame id first; max_results < 0: all of them. Not safe
  // concurrently with Add or another Query (it reuses the accumulators).
  std::vector<QueryResult> Query(const BowVector& bow, int max_results, std::int64_t max_frame) const;
  std::size_t size() const { return frames_.size(); }
  const BowVector& bow(FrameId frame) const { return frames_[frame]; }
  ScoringType scoring() const { return scoring_; }
  // Entries of the inverted index (one per word of each frame).
  std::size_t num_postings() const { return num_postings_; }

 private:
  struct Posting {
    FrameId frame;
    double weight;
  };
  ScoringType scoring_;
  std::size_t num_postings_ = 0;
  std::vector<std::vector<Posting>> postings_;  // per word, frames ascending
  std::vector<BowVector> frames_;
  mutable std::vector<double> accumulated_;  // per frame, zero between queries
};

// Hamming distance of two rows of `bytes` bytes.
int HammingDistance(const std::uint8_t* a, const std::uint8_t* b, int bytes);
// Squared L2 distance of two rows of `dim` floats.
float SquaredL2(const float* a, const float* b, int dim);
// The k-majority centre of binary rows (DBoW2's rule): bit i is set when at least
// ceil(n / 2) of the n rows have it set. `rows` point to rows of `bytes` bytes; `width` bits
// (the unused bits of the last byte stay 0).
std::vector<std::uint8_t> KMajorityCentre(const std::vector<const std::uint8_t*>& rows, int width);

}  // namespace loopdetect
