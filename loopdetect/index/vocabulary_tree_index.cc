#include "loopdetect/vocabulary_tree_index.h"

#include <cinttypes>
#include <cstdio>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/errors.h"
#include "loopdetect/scoring.h"

namespace loopdetect {

VocabularyTreeIndex::VocabularyTreeIndex(std::shared_ptr<const Vocabulary> vocabulary, int direct_index_levels_up)
    : database_(std::move(vocabulary), direct_index_levels_up) {}

std::string VocabularyTreeIndex::Description() const {
  char buffer[128];
  std::snprintf(buffer, sizeof(buffer), "vocabulary_tree vocabulary=%016" PRIx64 " direct_index_levels_up=%d",
                database_.vocabulary().checksum(), database_.direct_index_levels_up());
  return buffer;
}

IndexedFrame VocabularyTreeIndex::Describe(const std::vector<Descriptor256>& descriptors) const {
  IndexedFrame frame;
  database_.vocabulary().Transform(descriptors, database_.direct_index_levels_up(), &frame.bow, &frame.groups);
  return frame;
}

std::vector<QueryResult> VocabularyTreeIndex::Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const {
  return database_.Query(query.bow, max_results, max_frame);
}

double VocabularyTreeIndex::Score(const IndexedFrame& a, const IndexedFrame& b) const {
  return database_.vocabulary().Score(a.bow, b.bow);
}

double VocabularyTreeIndex::ScoreAdded(const IndexedFrame& query, FrameId frame) const {
  return database_.vocabulary().Score(query.bow, database_.bow(frame));
}

FrameId VocabularyTreeIndex::Add(const IndexedFrame& frame) { return database_.Add(frame.bow, frame.groups); }

std::size_t VocabularyTreeIndex::MemoryBytes() const {
  // The inverted index (postings with their spare room, per-frame word lists) and the direct index.
  std::size_t bytes = database_.inverted_index_bytes();
  for (FrameId f = 0; f < database_.size(); ++f) {
    const FeatureVector& fv = database_.direct_index(f);
    bytes += (fv.nodes.size() + fv.offsets.size() + fv.feature_indices.size()) * sizeof(std::uint32_t);
  }
  return bytes;
}

void VocabularyTreeIndex::Serialize(internal::BinaryWriter* out) const {
  out->PutString(Description());
  database_.Serialize(out);
}

void VocabularyTreeIndex::Deserialize(internal::BinaryReader* in) {
  const std::string description = in->GetString();
  if (description != Description())
    in->Fail("made by another index (saved: '" + description + "'; given: '" + Description() + "')");
  const int level = database_.direct_index_levels_up();
  Database loaded = Database::Deserialize(in, database_.shared_vocabulary());
  if (loaded.direct_index_levels_up() != level) in->Fail("direct index level differs from the index's");
  database_ = std::move(loaded);
}

DescriptorTreeIndex::DescriptorTreeIndex(std::shared_ptr<const DescriptorVocabulary> vocabulary, int direct_index_levels_up)
    : vocabulary_(std::move(vocabulary)),
      vocabulary_checksum_(0),
      direct_index_levels_up_(direct_index_levels_up),
      database_(vocabulary_ ? vocabulary_->scoring() : ScoringType::kL1) {
  if (!vocabulary_ || vocabulary_->num_words() == 0) throw InvalidArgumentError("DescriptorTreeIndex needs a non-empty vocabulary");
  if (direct_index_levels_up < 0 || direct_index_levels_up >= vocabulary_->levels())
    throw InvalidArgumentError("direct_index_levels_up must be in 0.." + std::to_string(vocabulary_->levels() - 1) + " (got " +
                               std::to_string(direct_index_levels_up) + ")");
  vocabulary_checksum_ = vocabulary_->checksum();
}

std::string DescriptorTreeIndex::Description() const {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), " vocabulary=%016" PRIx64 " direct_index_levels_up=%d", vocabulary_checksum_, direct_index_levels_up_);
  return "vocabulary_tree descriptors=" + DescribeKind(vocabulary_->kind(), vocabulary_->width()) + buffer;
}

IndexedFrame DescriptorTreeIndex::Describe(const std::vector<Descriptor256>& descriptors) const {
  if (descriptors.empty()) return {};
  throw InvalidArgumentError("the vocabulary is for " + DescribeKind(vocabulary_->kind(), vocabulary_->width()) +
                             " descriptors, got orb (256-bit binary) descriptors");
}

IndexedFrame DescriptorTreeIndex::DescribeFeatures(const Features& features) const {
  IndexedFrame frame;
  vocabulary_->Transform(features, direct_index_levels_up_, &frame.bow, &frame.groups);  // checks the kind
  return frame;
}

std::vector<QueryResult> DescriptorTreeIndex::Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const {
  return database_.Query(query.bow, max_results, max_frame);
}

double DescriptorTreeIndex::Score(const IndexedFrame& a, const IndexedFrame& b) const {
  return loopdetect::Score(vocabulary_->scoring(), a.bow, b.bow);
}

double DescriptorTreeIndex::ScoreAdded(const IndexedFrame& query, FrameId frame) const {
  return loopdetect::Score(vocabulary_->scoring(), query.bow, database_.bow(frame));
}

FrameId DescriptorTreeIndex::Add(const IndexedFrame& frame) {
  direct_index_.push_back(frame.groups);
  return database_.Add(frame.bow);
}

std::size_t DescriptorTreeIndex::MemoryBytes() const {
  std::size_t bytes = database_.num_postings() * (sizeof(FrameId) + sizeof(BowEntry));
  for (const FeatureVector& fv : direct_index_) bytes += (fv.nodes.size() + fv.offsets.size() + fv.feature_indices.size()) * sizeof(std::uint32_t);
  return bytes;
}

void DescriptorTreeIndex::Serialize(internal::BinaryWriter* out) const {
  out->PutString(Description());
  out->Put<std::uint64_t>(database_.size());
  for (FrameId f = 0; f < database_.size(); ++f) {
    const BowVector& bow = database_.bow(f);
    std::vector<WordId> words(bow.entries.size());
    std::vector<double> weights(bow.entries.size());
    for (std::size_t i = 0; i < bow.entries.size(); ++i) {
      words[i] = bow.entries[i].word;
      weights[i] = bow.entries[i].weight;
    }
    out->PutVector(words);
    out->PutVector(weights);
    out->PutVector(direct_index_[f].nodes);
    out->PutVector(direct_index_[f].offsets);
    out->PutVector(direct_index_[f].feature_indices);
  }
}

void DescriptorTreeIndex::Deserialize(internal::BinaryReader* in) {
  const std::string description = in->GetString();
  if (description != Description())
    in->Fail("made by another index (saved: '" + description + "'; given: '" + Description() + "')");
  const auto frames = in->Get<std::uint64_t>();
  DescriptorDatabase database(vocabulary_->scoring());
  std::vector<FeatureVector> direct_index;
  for (std::uint64_t f = 0; f < frames; ++f) {
    const auto words = in->GetVector<WordId>();
    const auto weights = in->GetVector<double>();
    if (words.size() != weights.size()) in->Fail("frame " + std::to_string(f) + ": words and weights differ in number");
    BowVector bow;
    for (std::size_t i = 0; i < words.size(); ++i) {
      if (words[i] >= vocabulary_->num_words() || (i > 0 && words[i] <= words[i - 1]))
        in->Fail("frame " + std::to_string(f) + ": bad word list");
      bow.entries.push_back({words[i], weights[i]});
    }
    FeatureVector fv;
    fv.nodes = in->GetVector<NodeId>();
    fv.offsets = in->GetVector<std::uint32_t>();
    fv.feature_indices = in->GetVector<std::uint32_t>();
    if (!fv.nodes.empty() ? fv.offsets.size() != fv.nodes.size() + 1 || fv.offsets.back() != fv.feature_indices.size()
                          : !fv.feature_indices.empty())
      in->Fail("frame " + std::to_string(f) + ": bad direct index");
    database.Add(bow);
    direct_index.push_back(std::move(fv));
  }
  database_ = std::move(database);
  direct_index_ = std::move(direct_index);
}

}  // namespace loopdetect
