// The hierarchical vocabulary tree (DBoW2) as a PlaceIndex: words from a trained vocabulary, the
// inverted + direct index of Database.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "loopdetect/database.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/place_index.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {

class VocabularyTreeIndex : public PlaceIndex {
 public:
  // `direct_index_levels_up`: the direct index's level counted up from the leaves (0 = words;
  // DLoopDetector uses 2 on a 6-level tree); InvalidArgumentError unless below the tree's depth.
  VocabularyTreeIndex(std::shared_ptr<const Vocabulary> vocabulary, int direct_index_levels_up);

  IndexMethod method() const override { return IndexMethod::kVocabularyTree; }
  // "vocabulary_tree vocabulary=<checksum> direct_index_levels_up=<n>"
  std::string Description() const override;
  IndexedFrame Describe(const std::vector<Descriptor256>& descriptors) const override;
  std::vector<QueryResult> Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const override;
  double Score(const IndexedFrame& a, const IndexedFrame& b) const override;
  // Against the stored vector (weights rounded to float).
  double ScoreAdded(const IndexedFrame& query, FrameId frame) const override;
  FrameId Add(const IndexedFrame& frame) override;
  FeatureVector Groups(FrameId frame) const override { return database_.direct_index(frame); }
  std::size_t size() const override { return database_.size(); }
  std::size_t num_entries() const override { return database_.num_postings(); }
  std::size_t MemoryBytes() const override;
  void Serialize(internal::BinaryWriter* out) const override;
  void Deserialize(internal::BinaryReader* in) override;

  const Database& database() const { return database_; }

 private:
  Database database_;
};

// The same method for descriptors other than 256-bit ORB (BRISK, AKAZE, SIFT, learned): words and
// direct index from a DescriptorVocabulary of that kind, DescriptorDatabase's inverted index.
// Describe(Descriptor256) is refused (it takes the kind of its vocabulary only).
class DescriptorTreeIndex : public PlaceIndex {
 public:
  // InvalidArgumentError unless direct_index_levels_up is below the tree's depth.
  DescriptorTreeIndex(std::shared_ptr<const DescriptorVocabulary> vocabulary, int direct_index_levels_up);

  IndexMethod method() const override { return IndexMethod::kVocabularyTree; }
  // "vocabulary_tree descriptors=sift (128 float) vocabulary=<checksum> direct_index_levels_up=<n>"
  std::string Description() const override;
  IndexedFrame Describe(const std::vector<Descriptor256>& descriptors) const override;
  IndexedFrame DescribeFeatures(const Features& features) const override;
  std::vector<QueryResult> Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const override;
  double Score(const IndexedFrame& a, const IndexedFrame& b) const override;
  double ScoreAdded(const IndexedFrame& query, FrameId frame) const override;
  FrameId Add(const IndexedFrame& frame) override;
  FeatureVector Groups(FrameId frame) const override { return direct_index_[frame]; }
  std::size_t size() const override { return database_.size(); }
  std::size_t num_entries() const override { return database_.num_postings(); }
  std::size_t MemoryBytes() const override;
  void Serialize(internal::BinaryWriter* out) const override;
  void Deserialize(internal::BinaryReader* in) override;

  const DescriptorVocabulary& vocabulary() const { return *vocabulary_; }

 private:
  std::shared_ptr<const DescriptorVocabulary> vocabulary_;
  std::uint64_t vocabulary_checksum_;
  int direct_index_levels_up_;
  DescriptorDatabase database_;
  std::vector<FeatureVector> direct_index_;
};

}  // namespace loopdetect
