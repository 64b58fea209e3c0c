#include "loopdetect/vocabulary_tree_index.h"

#include <cinttypes>
#include <cstdio>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/errors.h"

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

}  // namespace loopdetect
