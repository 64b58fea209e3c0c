#include "loopdetect/database.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/huge_pages.h"
#include "loopdetect/database/inverted_scoring.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

const char kDatabaseMagic[8] = {'L', 'D', 'D', 'B', '\r', '\n', '\x1a', '\n'};
constexpr std::uint32_t kDatabaseVersion = 1;

}  // namespace

// Overflow postings below which the arrays are never laid out anew (a few frames' worth: tiny
// databases rarely are), and the share of all postings above which they are.
constexpr std::size_t kMinOverflowPostings = 4096;
constexpr std::size_t kOverflowShareDivisor = 32;
// Work of an incremental re-layout done per Add (a unit: a posting or a spare slot written, or a
// word visited): kRelayoutWorkPerAdd plus kRelayoutWorkPerPosting per posting the frame adds. The
// latter bounds the postings added while a re-layout is in progress to 1/128 of its work (which
// bounds the new arrays' size), so that it ends long before the overflow can need another (that
// takes a growth of ~1/4, the room) and soon enough that the queries meanwhile, which read the
// words not yet moved with their full overflow, are few: ~1000 adds at 100k KITTI frames,
// ~1 ms each.
constexpr std::size_t kRelayoutWorkPerAdd = 4096;
constexpr std::size_t kRelayoutWorkPerPosting = 128;

namespace {

// A word's span in a new layout: its postings, a quarter more and 2 of room.
std::uint32_t SpanCapacity(std::uint64_t count) {
  const std::uint64_t capacity = count + count / 4 + 2;
  if (capacity > std::numeric_limits<std::uint32_t>::max()) throw InvalidArgumentError("database: a word has too many postings");
  return static_cast<std::uint32_t>(capacity);
}

}  // namespace

Database::Database(std::shared_ptr<const Vocabulary> vocabulary, int direct_index_levels_up)
    : vocabulary_(std::move(vocabulary)), direct_index_levels_up_(direct_index_levels_up) {
  if (!vocabulary_ || vocabulary_->empty()) throw InvalidArgumentError("Database needs a non-empty vocabulary");
  if (direct_index_levels_up < 0 || direct_index_levels_up >= vocabulary_->levels())
    throw InvalidArgumentError("direct_index_levels_up must be in 0.." + std::to_string(vocabulary_->levels() - 1) + " (got " +
                               std::to_string(direct_index_levels_up) + ")");
  spans_.resize(vocabulary_->num_words());
  overflow_.resize(vocabulary_->num_words());
}

FrameId Database::Add(const BowVector& bow, const FeatureVector& direct_index) { return AddFrame(bow, direct_index, true); }

FrameId Database::AddFrame(const BowVector& bow, const FeatureVector& direct_index, bool relayout) {
  if (direct_index_.size() >= std::numeric_limits<FrameId>::max()) throw InvalidArgumentError("database is full");
  for (const BowEntry& e : bow.entries)  // checked before anything is stored: a refused frame leaves no trace
    if (e.word >= spans_.size())
      throw InvalidArgumentError("bag of words has word " + std::to_string(e.word) + " outside the vocabulary");
  // Before this frame's postings, so that the work per posting bounds the postings added while the
  // re-layout is in progress (see kRelayoutWorkPerPosting).
  if (relayout_in_progress_) ContinueRelayout(kRelayoutWorkPerAdd + kRelayoutWorkPerPosting * bow.entries.size());
  const auto frame = static_cast<FrameId>(direct_index_.size());
  for (const BowEntry& e : bow.entries) {
    WordSpan& span = spans_[e.word];
    const auto weight = static_cast<float>(e.weight);
    if (span.size < span.capacity) {  // a full span stays full: the word's later postings follow in overflow_
      const bool moved = e.word < moved_words_;
      (moved ? next_frames_ : frames_)[span.begin + span.size] = frame;
      (moved ? next_weights_ : weights_)[span.begin + span.size] = weight;
      ++span.size;
    } else {
      overflow_[e.word].push_back({frame, weight});
      ++overflow_postings_;
    }
  }
  std::uint64_t offset = frame_word_offsets_.back();
  for (const BowEntry& e : bow.entries) {
    const std::size_t block = offset >> kFrameWordBlockBits;
    if (block == frame_word_blocks_.size()) frame_word_blocks_.emplace_back().reserve(std::size_t{1} << kFrameWordBlockBits);
    frame_word_blocks_[block].push_back(e.word);
    ++offset;
  }
  frame_word_offsets_.push_back(offset);
  num_postings_ += bow.entries.size();
  direct_index_.push_back(direct_index);
  accumulated_.push_back(0.0);
  if (relayout && !relayout_in_progress_ && overflow_postings_ > kMinOverflowPostings &&
      overflow_postings_ * kOverflowShareDivisor > num_postings_) {
    // Each word gets its count at its move, a quarter more and 2: with P postings now and at most
    // 1/128 of the work (the new size + the words) added meanwhile, the new size S satisfies
    // S <= 1.25 (P + (S + words) / 128) + 2 words, i.e. S < 1.263 P + 2.1 words: no reallocation.
    StartRelayout(num_postings_ + num_postings_ / 4 + num_postings_ / 64 + 3 * spans_.size());
  }
  return frame;
}

FrameId Database::Add(const std::vector<Descriptor256>& descriptors) {
  BowVector bow;
  FeatureVector fv;
  vocabulary_->Transform(descriptors, direct_index_levels_up_, &bow, &fv);
  return Add(bow, fv);
}

void Database::Relayout() {
  std::uint64_t total = 0;
  for (std::size_t w = 0; w < spans_.size(); ++w) total += SpanCapacity(spans_[w].size + overflow_[w].size());
  StartRelayout(total);
  ContinueRelayout(std::numeric_limits<std::size_t>::max());
}

void Database::StartRelayout(std::size_t reserve) {
  // Filled in order, once (no zero-filling first), on huge pages where the system has them: the
  // first-touch page faults of a few hundred MB would otherwise cost seconds on a VM. Reserving
  // only maps: the pages past what is filled are never touched.
  next_frames_.clear();
  next_weights_.clear();
  internal::ReserveHuge(&next_frames_, reserve);
  internal::ReserveHuge(&next_weights_, reserve);
  moved_words_ = 0;
  relayout_in_progress_ = true;
}

void Database::ContinueRelayout(std::size_t work) {
  std::size_t done = 0;
  while (moved_words_ < spans_.size() && done < work) {
    const std::size_t w = moved_words_;
    const WordSpan from = spans_[w];
    std::vector<Posting>& extra = overflow_[w];
    const std::uint64_t count = from.size + extra.size();
    const WordSpan to{next_frames_.size(), static_cast<std::uint32_t>(count), SpanCapacity(count)};
    next_frames_.insert(next_frames_.end(), frames_.begin() + from.begin, frames_.begin() + from.begin + from.size);
    next_weights_.insert(next_weights_.end(), weights_.begin() + from.begin, weights_.begin() + from.begin + from.size);
    for (const Posting& p : extra) {
      next_frames_.push_back(p.frame);
      next_weights_.push_back(p.weight);
    }
    overflow_postings_ -= extra.size();
    std::vector<Posting>().swap(extra);
    next_frames_.resize(to.begin + to.capacity);  // the spare room
    next_weights_.resize(next_frames_.size());
    spans_[w] = to;
    ++moved_words_;
    done += to.capacity + 1;
  }
  if (moved_words_ < spans_.size()) return;
  frames_ = std::move(next_frames_);
  weights_ = std::move(next_weights_);
  next_frames_ = {};
  next_weights_ = {};
  moved_words_ = 0;
  relayout_in_progress_ = false;
}

std::size_t Database::inverted_index_bytes() const {
  // The flat arrays by size: the rest of their reserve is never touched, so not resident.
  std::size_t bytes = (frames_.size() + next_frames_.size()) * sizeof(FrameId) + (weights_.size() + next_weights_.size()) * sizeof(float) +
                      spans_.capacity() * sizeof(WordSpan) + overflow_.capacity() * sizeof(std::vector<Posting>) +
                      frame_word_offsets_.capacity() * sizeof(std::uint64_t);
  for (const auto& o : overflow_) bytes += o.capacity() * sizeof(Posting);
  for (const auto& b : frame_word_blocks_) bytes += b.capacity() * sizeof(WordId);
  return bytes;
}

// One pass over the touched postings into a dense per-frame array; no per-posting bookkeeping,
// the array is scanned once afterwards (a 20k-frame scan costs less than tracking touches). The
// sums add each frame's terms in the order of the query's words, as the vector-per-word layout
// before did, so that the scores are the same bit for bit. The spans of the next words and their
// first postings are prefetched: a query's words are scattered over the index, and a posting
// list is short next to the latency of its first cache miss.
template <ScoringType S, bool kMixed>
void Database::Accumulate(const BowVector& bow, FrameId last, double log_eps) const {
  constexpr std::size_t kSpansAhead = 16, kPostingsAhead = 6, kAccumulatorsAhead = 8;
  double* acc = accumulated_.data();
  const BowEntry* entries = bow.entries.data();
  const std::size_t n = bow.entries.size(), words = spans_.size();
  const WordSpan* spans = spans_.data();
  const FrameId* frames = frames_.data();
  const float* weights = weights_.data();
  const FrameId* next_frames = next_frames_.data();
  const float* next_weights = next_weights_.data();
  const std::size_t moved = moved_words_;
  const std::vector<Posting>* overflow = overflow_.data();
  for (std::size_t i = 0; i < n; ++i) {
    if (i + kSpansAhead < n && entries[i + kSpansAhead].word < words) {
      __builtin_prefetch(spans + entries[i + kSpansAhead].word);
      __builtin_prefetch(overflow + entries[i + kSpansAhead].word);
    }
    if (i + kPostingsAhead < n && entries[i + kPostingsAhead].word < words) {
      const WordId ahead = entries[i + kPostingsAhead].word;
      const WordSpan& ahead_span = spans[ahead];
      const bool ahead_moved = kMixed && ahead < moved;
      __builtin_prefetch((ahead_moved ? next_frames : frames) + ahead_span.begin);
      __builtin_prefetch((ahead_moved ? next_weights : weights) + ahead_span.begin);
      // A full word's later postings are in its overflow list: two dependent misses (the
      // vector, then its first postings) that otherwise stall the query once words fill up.
      if (ahead_span.size == ahead_span.capacity) __builtin_prefetch(overflow[ahead].data());
    }
    const BowEntry& e = entries[i];
    if (e.word >= words) continue;
    const double q = e.weight;
    if (q <= 0.0) continue;
    const bool in_next = kMixed && e.word < moved;
    const FrameId* frames_w = in_next ? next_frames : frames;
    const float* weights_w = in_next ? next_weights : weights;
    const WordSpan span = spans[e.word];
    std::uint64_t end = span.begin + span.size;
    // Postings are in frame order: those past `last` (the query's dislocal window, usually) are
    // at the end, cut off before the loop so that it runs without a check.
    const bool past_last = span.size > 0 && frames_w[end - 1] > last;
    while (end > span.begin && frames_w[end - 1] > last) --end;
    // The frames' accumulators are scattered over the array (a cache miss each once it outgrows
    // the cache): prefetched a few postings ahead.
    std::uint64_t j = span.begin;
    for (; j + kAccumulatorsAhead < end; ++j) {
      __builtin_prefetch(acc + frames_w[j + kAccumulatorsAhead], 1);
      acc[frames_w[j]] += internal::PostingTerm<S>(q, weights_w[j], log_eps);
    }
    for (; j < end; ++j) acc[frames_w[j]] += internal::PostingTerm<S>(q, weights_w[j], log_eps);
    if (past_last || span.size < span.capacity) continue;  // the overflow is past `last`, or empty
    for (const Posting& p : overflow[e.word]) {
      if (p.frame > last) break;
      acc[p.frame] += internal::PostingTerm<S>(q, p.weight, log_eps);
    }
  }
}

std::vector<QueryResult> Database::Query(const BowVector& bow, int max_results, std::int64_t max_frame) const {
  if (max_frame < 0 || max_results <= 0 || direct_index_.empty()) return {};
  const auto last = static_cast<FrameId>(std::min<std::int64_t>(max_frame, static_cast<std::int64_t>(size()) - 1));
  const ScoringType scoring = vocabulary_->scoring();
  const double log_eps = std::log(std::numeric_limits<double>::epsilon());
  internal::WithScoring(scoring, [&](auto s) {
    if (relayout_in_progress_) Accumulate<decltype(s)::value, true>(bow, last, log_eps);
    else Accumulate<decltype(s)::value, false>(bow, last, log_eps);
  });
  const double kl_constant = internal::KlConstant(scoring, bow, log_eps);
  // Every term above is non-zero for positive weights, so a zero sum means "no shared word".
  // The best max_results frames: a heap, worst kept on top, ordered as internal::BestResults
  // orders (score, then lower frame first), which is a strict order, so the same frames in the
  // same order as its. Except for KL the score never decreases with the sum, so a frame whose sum
  // is below the worst kept one's cannot be better (equal score at best, and a higher frame id):
  // it is skipped without computing its score, which is what most frames are once the heap is full.
  struct Kept {
    double score, sum;
    FrameId frame;
  };
  const auto better = [](const Kept& a, const Kept& b) { return a.score > b.score || (a.score == b.score && a.frame < b.frame); };
  const auto k = std::min(static_cast<std::size_t>(max_results), static_cast<std::size_t>(last) + 1);
  std::vector<Kept> kept;
  kept.reserve(k);
  const bool monotone = scoring != ScoringType::kKL;
  // Sum below which a frame is skipped: -inf until the heap is full (and always for KL). One
  // branch a frame, not taken for most (`sum == 0` alone is taken at random on sparse data).
  double skip_below = -std::numeric_limits<double>::infinity();
  double* acc = accumulated_.data();
  for (FrameId f = 0; f <= last; ++f) {
    const double sum = acc[f];
    acc[f] = 0.0;
    if (!((sum != 0.0) & !(sum < skip_below))) continue;
    const Kept r{internal::ScoreOfSum(scoring, sum, kl_constant), sum, f};
    if (kept.size() < k) {
      kept.push_back(r);
      std::push_heap(kept.begin(), kept.end(), better);
    } else if (better(r, kept.front())) {
      std::pop_heap(kept.begin(), kept.end(), better);
      kept.back() = r;
      std::push_heap(kept.begin(), kept.end(), better);
    }
    if (monotone && kept.size() == k) skip_below = kept.front().sum;
  }
  std::sort(kept.begin(), kept.end(), better);
  std::vector<QueryResult> results(kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) results[i] = {kept[i].frame, kept[i].score};
  return results;
}

BowVector Database::bow(FrameId frame) const {
  if (frame >= size()) throw std::out_of_range("Database::bow: frame " + std::to_string(frame) + " is not in the database");
  BowVector bow;
  for (std::uint64_t i = frame_word_offsets_[frame]; i < frame_word_offsets_[frame + 1]; ++i) {
    const WordId w = frame_word_blocks_[i >> kFrameWordBlockBits][i & ((std::uint64_t{1} << kFrameWordBlockBits) - 1)];
    const WordSpan& span = spans_[w];
    const FrameId* begin = frames_of(w) + span.begin;
    const FrameId* end = begin + span.size;
    float weight;
    if (span.size > 0 && end[-1] >= frame) {
      weight = weights_of(w)[std::lower_bound(begin, end, frame) - frames_of(w)];
    } else {
      const auto& list = overflow_[w];
      weight = std::lower_bound(list.begin(), list.end(), frame, [](const Posting& p, FrameId f) { return p.frame < f; })->weight;
    }
    bow.entries.push_back({w, static_cast<double>(weight)});
  }
  return bow;
}

void Database::Serialize(internal::BinaryWriter* out) const {
  out->Put<std::uint64_t>(vocabulary_->checksum());
  out->Put<std::int32_t>(direct_index_levels_up_);
  out->Put<std::uint64_t>(size());
  for (FrameId f = 0; f < size(); ++f) {
    const BowVector b = bow(f);
    std::vector<WordId> words;
    std::vector<float> weights;
    for (const BowEntry& e : b.entries) {
      words.push_back(e.word);
      weights.push_back(static_cast<float>(e.weight));
    }
    out->PutVector(words);
    out->PutVector(weights);
    out->PutVector(direct_index_[f].nodes);
    out->PutVector(direct_index_[f].offsets);
    out->PutVector(direct_index_[f].feature_indices);
  }
}

Database Database::Deserialize(internal::BinaryReader* in, std::shared_ptr<const Vocabulary> vocabulary) {
  if (!vocabulary) throw InvalidArgumentError("Database::Load needs a vocabulary");
  const auto checksum = in->Get<std::uint64_t>();
  if (checksum != vocabulary->checksum()) {
    char buffer[128];
    std::snprintf(buffer, sizeof(buffer), "database built with another vocabulary (checksum %016llx; given %016llx)",
                  static_cast<unsigned long long>(checksum), static_cast<unsigned long long>(vocabulary->checksum()));
    in->Fail(buffer);
  }
  const auto levels_up = in->Get<std::int32_t>();
  if (levels_up < 0 || levels_up >= vocabulary->levels()) in->Fail("direct index level out of range");
  Database db(std::move(vocabulary), levels_up);
  const auto frames = in->Get<std::uint64_t>();
  if (frames > in->remaining()) in->Fail("frame count exceeds the file size");
  const std::size_t num_words = db.vocabulary_->num_words();
  const std::size_t num_nodes = db.vocabulary_->num_nodes();
  for (std::uint64_t f = 0; f < frames; ++f) {
    const auto words = in->GetVector<WordId>();
    const auto weights = in->GetVector<float>();
    FeatureVector fv;
    fv.nodes = in->GetVector<NodeId>();
    fv.offsets = in->GetVector<std::uint32_t>();
    fv.feature_indices = in->GetVector<std::uint32_t>();
    if (words.size() != weights.size()) in->Fail("frame " + std::to_string(f) + ": words and weights differ in number");
    BowVector bow;
    for (std::size_t i = 0; i < words.size(); ++i) {
      if (words[i] >= num_words || (i > 0 && words[i] <= words[i - 1]) || !(weights[i] >= 0.0f))
        in->Fail("frame " + std::to_string(f) + ": invalid bag of words");
      bow.entries.push_back({words[i], weights[i]});
    }
    const bool empty_ok = fv.nodes.empty() && fv.offsets.empty() && fv.feature_indices.empty();
    if (!empty_ok) {
      bool ok = fv.offsets.size() == fv.nodes.size() + 1 && fv.offsets.front() == 0 &&
                fv.offsets.back() == fv.feature_indices.size();
      for (std::size_t i = 0; ok && i < fv.nodes.size(); ++i)
        ok = fv.nodes[i] < num_nodes && fv.offsets[i] <= fv.offsets[i + 1] && (i == 0 || fv.nodes[i - 1] < fv.nodes[i]);
      if (!ok) in->Fail("frame " + std::to_string(f) + ": invalid direct index");
    }
    db.AddFrame(bow, fv, false);
  }
  db.Relayout();  // once, instead of the ~log(frames) times of adding the frames one by one
  return db;
}

void Database::Save(const std::string& path) const {
  internal::BinaryWriter body;
  Serialize(&body);
  internal::WriteFileAtomically(path, internal::SealFile(kDatabaseMagic, kDatabaseVersion, body.buffer()));
}

Database Database::Load(const std::string& path, std::shared_ptr<const Vocabulary> vocabulary) {
  const std::string content = internal::ReadFile(path);
  internal::BinaryReader in = internal::OpenSealedFile(content, path, kDatabaseMagic, kDatabaseVersion, "database");
  Database db = Deserialize(&in, std::move(vocabulary));
  if (in.remaining() != 0) in.Fail("trailing bytes after the database");
  return db;
}

}  // namespace loopdetect
