// Incrementally grown image database: an inverted index (word -> postings of frame + weight,
// each word's postings contiguous and in frame order) for queries whose cost is the postings
// they touch, and the direct index (FeatureVector) of every frame for geometric verification.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {
namespace internal {
class BinaryReader;
class BinaryWriter;
}  // namespace internal

using FrameId = std::uint32_t;

struct QueryResult {
  FrameId frame = 0;
  double score = 0.0;  // the vocabulary's scoring of query vs frame (1 = identical)

  friend bool operator==(const QueryResult& a, const QueryResult& b) { return a.frame == b.frame && a.score == b.score; }
};

class Database {
 public:
  // `direct_index_levels_up`: level of the direct index, counted up from the leaves (0 = words;
  // DLoopDetector uses 2 on a 6-level tree). The vocabulary must outlive nothing: it is shared.
  Database(std::shared_ptr<const Vocabulary> vocabulary, int direct_index_levels_up);

  // Appends a frame; returns its id (0, 1, 2, ... in order of addition).
  FrameId Add(const BowVector& bow, const FeatureVector& direct_index);
  // Transforms the descriptors with the database's vocabulary and level, then adds them.
  FrameId Add(const std::vector<Descriptor256>& descriptors);

  // The `max_results` frames with id <= `max_frame` that share a word with `bow`, best score
  // first (ties: lower frame id first). Frames sharing no word (score 0) are never returned.
  // Not safe concurrently with Add or another Query on the same database (it reuses a buffer).
  std::vector<QueryResult> Query(const BowVector& bow, int max_results, std::int64_t max_frame) const;

  std::size_t size() const { return direct_index_.size(); }
  std::size_t num_postings() const { return num_postings_; }
  // Whether the inverted index is being laid out anew over the coming adds (no effect on any
  // result; for tests and diagnostics).
  bool relayout_in_progress() const { return relayout_in_progress_; }
  // Bytes held by the inverted index (postings with their spare room, per-word spans and
  // overflow) and the per-frame word lists; not the direct index.
  std::size_t inverted_index_bytes() const;
  const Vocabulary& vocabulary() const { return *vocabulary_; }
  const std::shared_ptr<const Vocabulary>& shared_vocabulary() const { return vocabulary_; }
  int direct_index_levels_up() const { return direct_index_levels_up_; }
  const FeatureVector& direct_index(FrameId frame) const { return direct_index_[frame]; }
  // Rebuilt from the inverted index (weights as stored, i.e. rounded to float).
  BowVector bow(FrameId frame) const;

  // Binary file: magic "LDDB", version, vocabulary checksum, level, frames, then per frame its
  // bag of words and direct index, then a checksum. Written atomically. Load refuses a file made
  // with another vocabulary (FormatError naming the file and both checksums).
  void Save(const std::string& path) const;
  static Database Load(const std::string& path, std::shared_ptr<const Vocabulary> vocabulary);
  // The body of the file, for files that embed a database (the detector's checkpoint).
  void Serialize(internal::BinaryWriter* out) const;
  static Database Deserialize(internal::BinaryReader* in, std::shared_ptr<const Vocabulary> vocabulary);

 private:
  struct Posting {
    FrameId frame;
    float weight;
  };
  std::shared_ptr<const Vocabulary> vocabulary_;
  int direct_index_levels_up_;
  // The inverted index, per word its postings in frame order: word w's first postings in
  // flat arrays laid out word after word (frames_ / weights_ [spans_[w].begin, + size)), each
  // word's span with room to grow (a quarter more, and 2) so that a new frame's postings go
  // into place, and a query reads its words' postings as sequential streams in address order.
  // A posting that finds its word's span full goes to the word's overflow vector; once those hold
  // a thirty-second of all postings the arrays are laid out anew (each posting is copied about 6
  // times over the database's life). That re-layout is spread over the following adds, so that no
  // single Add copies the whole index (seconds at 100k frames): each Add first moves a bounded
  // number of words, in word order, into next_frames_ / next_weights_; words below moved_words_
  // are read and written there (their spans_ entries already describe the new layout), the others
  // still in frames_ / weights_, and the arrays are swapped once every word has moved. A word's
  // overflow vector belongs to whichever layout the word is in.
  struct WordSpan {
    std::uint64_t begin = 0;
    std::uint32_t size = 0;
    std::uint32_t capacity = 0;
  };
  std::vector<WordSpan> spans_;  // per word
  std::vector<FrameId> frames_;
  std::vector<float> weights_;
  std::vector<std::vector<Posting>> overflow_;  // per word, after its span's postings
  std::size_t overflow_postings_ = 0;
  bool relayout_in_progress_ = false;
  std::size_t moved_words_ = 0;  // 0 unless a re-layout is in progress
  std::vector<FrameId> next_frames_;
  std::vector<float> next_weights_;
  // Per frame, its words (to rebuild its vector): frame f's at [frame_word_offsets_[f], [f + 1])
  // in the concatenation of fixed-size blocks, and its direct index in a deque: one growing
  // vector would copy all of them in the Add that outgrows it (~0.7 s at 70k KITTI frames).
  static constexpr std::size_t kFrameWordBlockBits = 20;
  std::vector<std::uint64_t> frame_word_offsets_ = {0};
  std::vector<std::vector<WordId>> frame_word_blocks_;
  std::deque<FeatureVector> direct_index_;
  std::size_t num_postings_ = 0;
  FrameId AddFrame(const BowVector& bow, const FeatureVector& direct_index, bool relayout);
  // A whole re-layout at once (after loading).
  void Relayout();
  // Starts an incremental one, the new arrays reserved for at most `reserve` postings and room.
  void StartRelayout(std::size_t reserve);
  // Moves words into the new layout until about `work` postings, room and words are moved (at
  // least one word); swaps the layouts once all are.
  void ContinueRelayout(std::size_t work);
  // The arrays that word w's span points into.
  const FrameId* frames_of(WordId w) const { return w < moved_words_ ? next_frames_.data() : frames_.data(); }
  const float* weights_of(WordId w) const { return w < moved_words_ ? next_weights_.data() : weights_.data(); }
  // kMixed: a re-layout is in progress (each word's arrays chosen as it is read).
  template <ScoringType S, bool kMixed>
  void Accumulate(const BowVector& bow, FrameId last, double log_eps) const;
  // Query scratch: dense accumulated score per frame, all zero between queries.
  mutable std::vector<double> accumulated_;
};

}  // namespace loopdetect
