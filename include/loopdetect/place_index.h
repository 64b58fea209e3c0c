// The place index: the image-database level of the pipeline, behind one interface so that the
// detector's islands, temporal consistency and geometric verification run unchanged on every
// method. Methods: the hierarchical vocabulary tree (trained, DBoW2), HashBoW (words are hash
// codes of selected descriptor bits; random bits need no training) and HBST (a binary search tree
// over the descriptors themselves, grown online).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/database.h"
#include "loopdetect/descriptor.h"
#include "loopdetect/features.h"

namespace loopdetect {
namespace internal {
class BinaryReader;
class BinaryWriter;
}  // namespace internal

enum class IndexMethod { kVocabularyTree, kHashBow, kHbst };

std::string ToString(IndexMethod method);  // "vocabulary_tree", "hashbow", "hbst"
// Parses the names above (case-insensitive, '-' accepted for '_'); InvalidArgumentError listing
// the valid names otherwise.
IndexMethod ParseIndexMethod(const std::string& name);

// One frame as an index sees it: computed once from the frame's descriptors (Describe), then
// queried, scored and added. Fields a method does not use stay empty.
struct IndexedFrame {
  // Weighted words (vocabulary_tree, hashbow), normalised as the method's scoring requires.
  BowVector bow;
  // The direct index: the frame's features grouped so that verification compares a query feature
  // only with match features of the same group (vocabulary node, hash code, tree leaf).
  FeatureVector groups;
  // The descriptors themselves (hbst, which matches descriptors rather than words).
  std::vector<Descriptor256> descriptors;
};

class PlaceIndex {
 public:
  virtual ~PlaceIndex() = default;

  virtual IndexMethod method() const = 0;
  // The method and every parameter that changes results (e.g. "hashbow bits=12 ..."): saved
  // detectors and databases record it and refuse to load into an index whose description differs.
  virtual std::string Description() const = 0;

  // The frame's representation against the index as it is now. Const: safe concurrently with
  // other const calls, not with Add.
  virtual IndexedFrame Describe(const std::vector<Descriptor256>& descriptors) const = 0;
  // The same for a frame's features of any kind: ORB features go to Describe; a method that
  // takes other kinds overrides this. InvalidArgumentError naming the method and the kind it got
  // otherwise.
  virtual IndexedFrame DescribeFeatures(const Features& features) const;
  // The `max_results` added frames with id <= `max_frame` that score above 0 against `query`, best
  // score first (ties: lower frame id first); scores on the method's scale, 1 = identical.
  // Not safe concurrently with Add or another Query (it may reuse scratch buffers).
  virtual std::vector<QueryResult> Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const = 0;
  // Score of two described frames on Query's scale (DLoopDetector's normalisation by the score of
  // the previous frame).
  virtual double Score(const IndexedFrame& a, const IndexedFrame& b) const = 0;
  // Score of `query` against an added frame, on Query's scale.
  virtual double ScoreAdded(const IndexedFrame& query, FrameId frame) const = 0;
  // Appends a described frame; returns its id (0, 1, 2, ... in order of addition). `frame` must
  // have been described by this index, after the previous Add.
  virtual FrameId Add(const IndexedFrame& frame) = 0;
  // The direct index of an added frame, consistent with a query described now.
  virtual FeatureVector Groups(FrameId frame) const = 0;
  // True when Groups() of an added frame may change as frames are added (hbst: leaves split), so
  // that a verification of two added frames must not be reused after an Add.
  virtual bool GroupsChangeWithAdds() const { return false; }

  virtual std::size_t size() const = 0;
  // Entries the index holds, what its memory and query cost grow with (postings of an inverted
  // index, descriptors of a tree).
  virtual std::size_t num_entries() const = 0;
  // Bytes held by the index (postings, trees, stored descriptors), approximately.
  virtual std::size_t MemoryBytes() const = 0;

  // The index's state after its Description (the detector's checkpoint embeds it).
  virtual void Serialize(internal::BinaryWriter* out) const = 0;
  // Replaces this index's frames by those serialised by an index with the same Description;
  // FormatError otherwise or on a corrupt body.
  virtual void Deserialize(internal::BinaryReader* in) = 0;
};

}  // namespace loopdetect
