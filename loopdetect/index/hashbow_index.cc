#include "loopdetect/hashbow_index.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <unordered_map>
#include <utility>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/random.h"
#include "loopdetect/database/inverted_scoring.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

const char kBitsMagic[8] = {'L', 'D', 'H', 'B', 'I', 'T', 'S', '\x1a'};
constexpr std::uint32_t kBitsVersion = 1;
constexpr int kMinBits = 4;
constexpr int kMaxBits = 24;
constexpr int kMaxTables = 8;
// Word ids are (table << bits) | code; up to this many ids the code -> postings slot map is a
// flat array (1 MB), above it a hash map (b = 20..24 would otherwise need 2^24 entries per table).
constexpr std::uint64_t kMaxDenseWords = std::uint64_t{1} << 18;
constexpr std::uint32_t kNoSlot = std::numeric_limits<std::uint32_t>::max();

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Hex64(std::uint64_t v) {
  char buffer[17];
  std::snprintf(buffer, sizeof(buffer), "%016llx", static_cast<unsigned long long>(v));
  return buffer;
}

// Entropy (nats) of the partition of `n` items into groups of sizes `counts` (zeros allowed).
double Entropy(const std::vector<std::uint32_t>& counts, double n) {
  double h = 0.0;
  for (std::uint32_t c : counts)
    if (c > 0) h -= c / n * std::log(c / n);
  return h;
}

// Weights use the IDF of the frames added so far, for the added frames as for the query: each
// posting stores the frame's term frequency, the IDF of its word is applied when a query reads
// it, and each frame's norm under the current IDF is kept up to date from three running sums
// (updating them costs Add one pass over the postings of the frame's words, as a query makes).
// Weighting each frame once with the IDF of the frames before it instead (frozen) leaves the
// early frames nearly unweighted: on UKBench-56 (12 bits, L1) it lost 0.05 mAP.
class HashBowIndex final : public PlaceIndex {
 public:
  HashBowIndex(const HashBowOptions& options, HashBowBits bits) : options_(options), bits_(std::move(bits)) {
    num_words_ = static_cast<std::uint64_t>(bits_.num_tables()) << bits_.bits_per_table;
    if (num_words_ <= kMaxDenseWords) dense_slot_.assign(num_words_, kNoSlot);
    frame_offsets_.push_back(0);
    use_idf_ = options_.weighting == WeightingType::kTfIdf || options_.weighting == WeightingType::kIdf;
    l2_ = RequiredNorm(options_.scoring) == NormType::kL2;
  }

  IndexMethod method() const override { return IndexMethod::kHashBow; }

  std::string Description() const override {
    return "hashbow bits=" + std::to_string(options_.bits) + " tables=" + std::to_string(options_.num_tables) +
           " selection=" + ToString(options_.bit_selection) +
           (options_.bit_selection == HashBowBitSelection::kRandom ? " seed=" + std::to_string(options_.seed) : "") +
           " positions=" + Hex64(bits_.checksum()) + " scoring=" + ToString(options_.scoring) +
           " weighting=" + ToString(options_.weighting) + " idf=smooth-current group_bits=" + std::to_string(options_.group_bits);
  }

  IndexedFrame Describe(const std::vector<Descriptor256>& descriptors) const override {
    IndexedFrame out;
    const int b = bits_.bits_per_table, tables = bits_.num_tables();
    const std::size_t n = descriptors.size();
    // Words of every (feature, table), then counted by sorting.
    std::vector<WordId> words(n * tables);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> groups(n);  // (group, feature)
    const std::uint32_t group_mask = (std::uint32_t{1} << options_.group_bits) - 1u;
    for (std::size_t i = 0; i < n; ++i) {
      for (int t = 0; t < tables; ++t) {
        const std::uint32_t code = HashBowCode(descriptors[i], bits_.positions.data() + t * b, b);
        words[i * tables + t] = (static_cast<WordId>(t) << b) | code;
        if (t == 0) groups[i] = {code & group_mask, static_cast<std::uint32_t>(i)};
      }
    }
    std::sort(words.begin(), words.end());
    const double a = IdfOffset();
    for (std::size_t i = 0; i < words.size();) {
      std::size_t j = i;
      while (j < words.size() && words[j] == words[i]) ++j;
      const double g = Term(static_cast<double>(j - i), static_cast<double>(words.size()));
      out.bow.entries.push_back({words[i], use_idf_ ? g * Idf(words[i], a) : g});
      i = j;
    }
    Normalize(RequiredNorm(options_.scoring), &out.bow);
    std::sort(groups.begin(), groups.end());
    FeatureVector& fv = out.groups;
    for (const auto& [group, feature] : groups) {
      if (fv.nodes.empty() || fv.nodes.back() != group) {
        fv.nodes.push_back(group);
        fv.offsets.push_back(static_cast<std::uint32_t>(fv.feature_indices.size()));
      }
      fv.feature_indices.push_back(feature);
    }
    if (!fv.nodes.empty()) fv.offsets.push_back(static_cast<std::uint32_t>(fv.feature_indices.size()));
    return out;
  }

  std::vector<QueryResult> Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const override {
    if (max_frame < 0 || max_results <= 0 || size() == 0) return {};
    const auto last = static_cast<FrameId>(std::min<std::int64_t>(max_frame, static_cast<std::int64_t>(size()) - 1));
    const double a = IdfOffset();
    for (FrameId f = 0; f <= last; ++f) inv_norm_[f] = InverseNorm(f, a);
    const BowVector& bow = query.bow;
    const double log_eps = std::log(std::numeric_limits<double>::epsilon());
    internal::WithScoring(options_.scoring, [&](auto s) { Accumulate<decltype(s)::value>(bow, last, a, log_eps); });
    const double kl_constant = internal::KlConstant(options_.scoring, bow, log_eps);
    internal::BestResults best(static_cast<std::size_t>(max_results), static_cast<std::size_t>(last) + 1);
    for (FrameId f = 0; f <= last; ++f) {
      const double acc = accumulated_[f];
      if (acc == 0.0) continue;  // no shared word (every term is non-zero for positive weights)
      accumulated_[f] = 0.0;
      const double score = internal::ScoreOfSum(options_.scoring, acc, kl_constant);
      if (score > 0.0) best.Offer({f, score});
    }
    return best.Take();
  }

  double Score(const IndexedFrame& x, const IndexedFrame& y) const override { return loopdetect::Score(options_.scoring, x.bow, y.bow); }

  double ScoreAdded(const IndexedFrame& query, FrameId frame) const override {
    if (frame >= size())
      throw InvalidArgumentError("hashbow: frame " + std::to_string(frame) + " not added (" + std::to_string(size()) + " frames)");
    return loopdetect::Score(options_.scoring, query.bow, StoredBow(frame));
  }

  FrameId Add(const IndexedFrame& frame) override {
    const auto& entries = frame.bow.entries;
    for (std::size_t i = 0; i < entries.size(); ++i) {
      if (entries[i].word >= num_words_)
        throw InvalidArgumentError("hashbow: word " + std::to_string(entries[i].word) + " outside the index's " +
                                   std::to_string(num_words_) + " words (frame described by another index?)");
      if (i > 0 && entries[i].word <= entries[i - 1].word) throw InvalidArgumentError("hashbow: bag of words not sorted");
      if (!(entries[i].weight > 0.0) || !std::isfinite(entries[i].weight)) throw InvalidArgumentError("hashbow: invalid word weight");
    }
    // Back from the described weights (TF x IDF of now, normalised) to the term frequencies.
    std::vector<WordId> words;
    std::vector<float> terms;
    const double a = IdfOffset();
    double sum = 0.0;
    for (const BowEntry& e : entries) sum += use_idf_ ? e.weight / Idf(e.word, a) : e.weight;
    const bool counted = options_.weighting == WeightingType::kTfIdf || options_.weighting == WeightingType::kTf;
    for (const BowEntry& e : entries) {
      words.push_back(e.word);
      terms.push_back(counted ? static_cast<float>((use_idf_ ? e.weight / Idf(e.word, a) : e.weight) / sum) : 1.0f);
    }
    return AddTerms(words, terms, frame.groups);
  }

  FeatureVector Groups(FrameId frame) const override { return groups_.at(frame); }

  std::size_t size() const override { return groups_.size(); }
  std::size_t num_entries() const override { return frame_words_.size(); }  // one posting per word of a frame

  std::size_t MemoryBytes() const override {
    std::size_t bytes = sizeof(*this) + dense_slot_.capacity() * sizeof(std::uint32_t) +
                        sparse_slot_.size() * (sizeof(std::pair<WordId, std::uint32_t>) + 2 * sizeof(void*)) +
                        postings_.capacity() * sizeof(std::vector<Posting>) + frame_words_.capacity() * sizeof(WordId) +
                        frame_offsets_.capacity() * sizeof(std::size_t) + groups_.capacity() * sizeof(FeatureVector) +
                        (sum0_.capacity() + sum1_.capacity() + sum2_.capacity() + accumulated_.capacity() + inv_norm_.capacity()) *
                            sizeof(double);
    for (const auto& p : postings_) bytes += p.capacity() * sizeof(Posting);
    for (const FeatureVector& fv : groups_)
      bytes += (fv.nodes.capacity() + fv.offsets.capacity() + fv.feature_indices.capacity()) * sizeof(std::uint32_t);
    return bytes;
  }

  void Serialize(internal::BinaryWriter* out) const override {
    out->PutString(Description());
    out->Put<std::uint64_t>(size());
    for (FrameId f = 0; f < size(); ++f) {
      const std::vector<WordId> words(frame_words_.begin() + frame_offsets_[f], frame_words_.begin() + frame_offsets_[f + 1]);
      std::vector<float> terms;
      for (WordId w : words) terms.push_back(StoredTerm(w, f));
      out->PutVector(words);
      out->PutVector(terms);
      out->PutVector(groups_[f].nodes);
      out->PutVector(groups_[f].offsets);
      out->PutVector(groups_[f].feature_indices);
    }
  }

  void Deserialize(internal::BinaryReader* in) override {
    const std::string description = in->GetString();
    if (description != Description()) in->Fail("index saved as '" + description + "' cannot be loaded into '" + Description() + "'");
    const auto frames = in->Get<std::uint64_t>();
    if (frames > in->remaining()) in->Fail("frame count exceeds the file size");
    // Replayed Add by Add into a fresh index, so that the running sums are bit-identical.
    HashBowIndex loaded(options_, bits_);
    const std::uint64_t num_groups = std::uint64_t{1} << options_.group_bits;
    for (std::uint64_t f = 0; f < frames; ++f) {
      const auto words = in->GetVector<WordId>();
      const auto terms = in->GetVector<float>();
      FeatureVector fv;
      fv.nodes = in->GetVector<NodeId>();
      fv.offsets = in->GetVector<std::uint32_t>();
      fv.feature_indices = in->GetVector<std::uint32_t>();
      const std::string where = "frame " + std::to_string(f) + ": ";
      if (words.size() != terms.size()) in->Fail(where + "words and term frequencies differ in number");
      for (std::size_t i = 0; i < words.size(); ++i)
        if (words[i] >= num_words_ || (i > 0 && words[i] <= words[i - 1]) || !(terms[i] > 0.0f) || !std::isfinite(terms[i]))
          in->Fail(where + "invalid bag of words");
      const bool empty_ok = fv.nodes.empty() && fv.offsets.empty() && fv.feature_indices.empty();
      if (!empty_ok) {
        bool ok = fv.offsets.size() == fv.nodes.size() + 1 && fv.offsets.front() == 0 && fv.offsets.back() == fv.feature_indices.size();
        for (std::size_t i = 0; ok && i < fv.nodes.size(); ++i)
          ok = fv.nodes[i] < num_groups && fv.offsets[i] <= fv.offsets[i + 1] && (i == 0 || fv.nodes[i - 1] < fv.nodes[i]);
        if (!ok) in->Fail(where + "invalid direct index");
      }
      loaded.AddTerms(words, terms, fv);
    }
    *this = std::move(loaded);
  }

 private:
  struct Posting {
    FrameId frame;
    float term;  // the frame's term frequency of the word (tf, tf-idf) or 1 (idf, binary)
  };

  HashBowIndex& operator=(HashBowIndex&&) = default;

  // Term of a word seen `count` times among `total` words: the term frequency for tf and tf-idf
  // (DBoW2 counts occurrences; normalised here so that stored terms do not depend on the frame's
  // feature count), 1 for idf and binary (DBoW2 adds those once per word).
  double Term(double count, double total) const {
    const bool counted = options_.weighting == WeightingType::kTfIdf || options_.weighting == WeightingType::kTf;
    return counted ? count / total : 1.0;
  }
  // idf(w) = log((1 + N) / (1 + n_w)) + 1 = IdfOffset() - log(1 + n_w).
  double IdfOffset() const { return std::log(1.0 + static_cast<double>(size())) + 1.0; }
  double Idf(WordId word, double offset) const {
    const std::uint32_t slot = Slot(word);
    return offset - std::log(1.0 + (slot == kNoSlot ? 0.0 : static_cast<double>(postings_[slot].size())));
  }
  // 1 / the frame's norm under the current IDF: with c_w = log(1 + n_w) and idf = A - c_w,
  // L1: sum t (A - c) = A S0 - S1; L2: sum t^2 (A - c)^2 = A^2 S0 - 2 A S1 + S2.
  double InverseNorm(FrameId f, double a) const {
    double norm = 0.0;
    if (!use_idf_) {
      norm = l2_ ? std::sqrt(sum0_[f]) : sum0_[f];
    } else if (l2_) {
      norm = std::sqrt(std::max(0.0, a * a * sum0_[f] - 2.0 * a * sum1_[f] + sum2_[f]));
    } else {
      norm = a * sum0_[f] - sum1_[f];
    }
    return norm > 0.0 ? 1.0 / norm : 0.0;
  }

  FrameId AddTerms(const std::vector<WordId>& words, const std::vector<float>& terms, const FeatureVector& groups) {
    if (size() >= std::numeric_limits<FrameId>::max()) throw InvalidArgumentError("hashbow index is full");
    const auto id = static_cast<FrameId>(size());
    sum0_.push_back(0.0);
    sum1_.push_back(0.0);
    sum2_.push_back(0.0);
    for (std::size_t i = 0; i < words.size(); ++i) {
      std::vector<Posting>& list = postings_[SlotOrCreate(words[i])];
      const double c_old = std::log(1.0 + static_cast<double>(list.size()));
      const double c_new = std::log(2.0 + static_cast<double>(list.size()));
      if (use_idf_) {
        // n_w grows by one: every frame holding w sees its c_w move from c_old to c_new.
        const double d1 = c_new - c_old, d2 = c_new * c_new - c_old * c_old;
        for (const Posting& p : list) {
          const double t = l2_ ? static_cast<double>(p.term) * p.term : p.term;
          sum1_[p.frame] += t * d1;
          sum2_[p.frame] += t * d2;
        }
      }
      list.push_back({id, terms[i]});
      const double t = l2_ ? static_cast<double>(terms[i]) * terms[i] : terms[i];
      sum0_[id] += t;
      sum1_[id] += t * c_new;
      sum2_[id] += t * c_new * c_new;
      frame_words_.push_back(words[i]);
    }
    frame_offsets_.push_back(frame_words_.size());
    groups_.push_back(groups);
    accumulated_.push_back(0.0);
    inv_norm_.push_back(0.0);
    return id;
  }

  std::uint32_t Slot(WordId word) const {
    if (word >= num_words_) return kNoSlot;
    if (!dense_slot_.empty()) return dense_slot_[word];
    const auto it = sparse_slot_.find(word);
    return it == sparse_slot_.end() ? kNoSlot : it->second;
  }

  std::uint32_t SlotOrCreate(WordId word) {
    std::uint32_t slot = Slot(word);
    if (slot != kNoSlot) return slot;
    slot = static_cast<std::uint32_t>(postings_.size());
    postings_.emplace_back();
    if (!dense_slot_.empty()) {
      dense_slot_[word] = slot;
    } else {
      sparse_slot_.emplace(word, slot);
    }
    return slot;
  }

  // The stored term of `word` in `frame` (binary search of the word's frame-ordered postings).
  float StoredTerm(WordId word, FrameId frame) const {
    const auto& list = postings_[Slot(word)];
    const auto it = std::lower_bound(list.begin(), list.end(), frame, [](const Posting& p, FrameId f) { return p.frame < f; });
    return it->term;
  }

  // An added frame's weights under the current IDF, normalised (what Query scores against).
  BowVector StoredBow(FrameId frame) const {
    const double a = IdfOffset();
    const double inv = InverseNorm(frame, a);
    BowVector bow;
    for (std::size_t i = frame_offsets_[frame]; i < frame_offsets_[frame + 1]; ++i) {
      const WordId w = frame_words_[i];
      bow.entries.push_back({w, StoredTerm(w, frame) * (use_idf_ ? Idf(w, a) : 1.0) * inv});
    }
    return bow;
  }

  // One pass over the touched postings into a dense per-frame array (as Database::Accumulate);
  // a posting's weight is its term x the word's current IDF x its frame's inverse norm.
  template <ScoringType S>
  void Accumulate(const BowVector& bow, FrameId last, double a, double log_eps) const {
    double* acc = accumulated_.data();
    const double* inv_norm = inv_norm_.data();
    for (const BowEntry& e : bow.entries) {
      const double q = e.weight;
      if (!(q > 0.0)) continue;
      const std::uint32_t slot = Slot(e.word);
      if (slot == kNoSlot) continue;
      const std::vector<Posting>& list = postings_[slot];
      const double idf = use_idf_ ? a - std::log(1.0 + static_cast<double>(list.size())) : 1.0;
      for (const Posting& p : list) {
        if (p.frame > last) break;  // postings are in frame order
        acc[p.frame] += internal::PostingTerm<S>(q, p.term * idf * inv_norm[p.frame], log_eps);
      }
    }
  }

  HashBowOptions options_;
  HashBowBits bits_;
  bool use_idf_ = true;
  bool l2_ = false;  // the scoring needs L2-normalised vectors (else L1)
  std::uint64_t num_words_ = 0;
  std::vector<std::uint32_t> dense_slot_;                 // word -> postings slot (small codes)
  std::unordered_map<WordId, std::uint32_t> sparse_slot_;  // same, for large codes
  std::vector<std::vector<Posting>> postings_;             // per slot, frames ascending
  // Per frame (CSR): its words, to rebuild its vector.
  std::vector<WordId> frame_words_;
  std::vector<std::size_t> frame_offsets_;
  std::vector<FeatureVector> groups_;
  // Per frame, with p = 1 (L1) or 2 (L2) and c_w = log(1 + n_w): sum t^p, sum t^p c, sum t^p c^2.
  std::vector<double> sum0_, sum1_, sum2_;
  // Query scratch: accumulated score per frame, all zero between queries; inverse norms.
  mutable std::vector<double> accumulated_;
  mutable std::vector<double> inv_norm_;
};

}  // namespace

std::string ToString(HashBowBitSelection selection) {
  switch (selection) {
    case HashBowBitSelection::kRandom: return "random";
    case HashBowBitSelection::kTrained: return "trained";
  }
  return "unknown";
}

HashBowBitSelection ParseHashBowBitSelection(const std::string& name) {
  const std::string n = Lower(name);
  if (n == "random") return HashBowBitSelection::kRandom;
  if (n == "trained") return HashBowBitSelection::kTrained;
  throw InvalidArgumentError("unknown hashbow bit selection '" + name + "' (expected random or trained)");
}

std::uint64_t HashBowBits::checksum() const {
  internal::BinaryWriter w;
  w.Put<std::int32_t>(bits_per_table);
  w.PutVector(positions);
  return internal::Hash64(w.buffer().data(), w.buffer().size());
}

void HashBowBits::Check(const std::string& what) const {
  std::string errors;
  if (bits_per_table < kMinBits || bits_per_table > kMaxBits) {
    errors += " bits_per_table must be in 4..24 (got " + std::to_string(bits_per_table) + ");";
  } else if (positions.empty() || positions.size() % bits_per_table != 0 || num_tables() > kMaxTables) {
    errors += " " + std::to_string(positions.size()) + " positions do not fill 1..8 tables of " + std::to_string(bits_per_table) + " bits;";
  } else {
    for (int t = 0; t < num_tables(); ++t) {
      std::vector<bool> seen(Descriptor256::kBits, false);
      for (int j = 0; j < bits_per_table; ++j) {
        const int p = positions[t * bits_per_table + j];
        if (p >= Descriptor256::kBits) {
          errors += " table " + std::to_string(t) + " has position " + std::to_string(p) + " >= 256;";
        } else if (seen[p]) {
          errors += " table " + std::to_string(t) + " has position " + std::to_string(p) + " twice;";
        } else {
          seen[p] = true;
        }
      }
    }
  }
  if (!errors.empty()) throw InvalidArgumentError(what + ": invalid hashbow bits:" + errors);
}

void HashBowOptions::Check() const {
  std::string errors;
  if (bits < kMinBits || bits > kMaxBits) errors += " bits must be in 4..24 (got " + std::to_string(bits) + ");";
  if (bit_selection != HashBowBitSelection::kRandom && bit_selection != HashBowBitSelection::kTrained)
    errors += " bit_selection is not a HashBowBitSelection value;";
  if (num_tables < 1 || num_tables > kMaxTables) errors += " num_tables must be in 1..8 (got " + std::to_string(num_tables) + ");";
  if (static_cast<int>(scoring) < 0 || static_cast<int>(scoring) > 5) errors += " scoring is not a ScoringType value;";
  if (static_cast<int>(weighting) < 0 || static_cast<int>(weighting) > 3) errors += " weighting is not a WeightingType value;";
  if (group_bits < 0 || group_bits > std::min(bits, kMaxBits))
    errors += " group_bits must be in 0..bits (got " + std::to_string(group_bits) + ", bits " + std::to_string(bits) + ");";
  if (!errors.empty()) throw InvalidArgumentError("invalid hashbow options:" + errors);
}

HashBowBits RandomHashBowBits(int bits, int num_tables, std::uint64_t seed) {
  if (bits < kMinBits || bits > kMaxBits || num_tables < 1 || num_tables > kMaxTables)
    throw InvalidArgumentError("RandomHashBowBits: bits must be in 4..24 and num_tables in 1..8 (got " + std::to_string(bits) + ", " +
                               std::to_string(num_tables) + ")");
  HashBowBits out;
  out.bits_per_table = bits;
  internal::Random random(seed);
  for (int t = 0; t < num_tables; ++t) {
    // Partial Fisher-Yates: the first `bits` entries of a uniformly shuffled 0..255.
    std::uint16_t all[Descriptor256::kBits];
    for (int i = 0; i < Descriptor256::kBits; ++i) all[i] = static_cast<std::uint16_t>(i);
    for (int j = 0; j < bits; ++j) {
      const int k = j + static_cast<int>(random.Below(Descriptor256::kBits - j));
      std::swap(all[j], all[k]);
      out.positions.push_back(all[j]);
    }
  }
  return out;
}

HashBowBits TrainHashBowBits(const std::vector<Descriptor256>& training, int bits, int num_tables) {
  if (training.empty()) throw InvalidArgumentError("TrainHashBowBits: no training descriptors");
  if (bits < kMinBits || bits > kMaxBits || num_tables < 1 || num_tables > kMaxTables || bits * num_tables > Descriptor256::kBits)
    throw InvalidArgumentError("TrainHashBowBits: bits must be in 4..24, num_tables in 1..8 and bits x num_tables <= 256 (got " +
                               std::to_string(bits) + ", " + std::to_string(num_tables) + ")");
  const std::size_t n = training.size();
  const double dn = static_cast<double>(n);
  HashBowBits out;
  out.bits_per_table = bits;
  std::vector<bool> used(Descriptor256::kBits, false);
  for (int t = 0; t < num_tables; ++t) {
    // Each descriptor's current code, relabelled densely (cell ids 0..cells-1) so that the
    // counts stay arrays of at most n entries whatever the code length.
    std::vector<std::uint32_t> cell(n, 0);
    std::uint32_t cells = 1;
    std::vector<std::uint32_t> ones, counts(1, static_cast<std::uint32_t>(n)), split;
    for (int j = 0; j < bits; ++j) {
      int best = -1;
      double best_entropy = -1.0;
      for (int p = 0; p < Descriptor256::kBits; ++p) {
        if (used[p]) continue;
        ones.assign(cells, 0);
        for (std::size_t i = 0; i < n; ++i) ones[cell[i]] += training[i].Bit(p);
        split.clear();
        for (std::uint32_t c = 0; c < cells; ++c) {
          split.push_back(ones[c]);
          split.push_back(counts[c] - ones[c]);
        }
        const double h = Entropy(split, dn);
        if (h > best_entropy + 1e-12) {  // ties (up to rounding): keep the lowest position
          best_entropy = h;
          best = p;
        }
      }
      used[best] = true;
      out.positions.push_back(static_cast<std::uint16_t>(best));
      // Refine the cells by the chosen bit and relabel the non-empty ones.
      std::vector<std::uint32_t> relabel(2 * cells, kNoSlot);
      std::uint32_t next = 0;
      for (std::size_t i = 0; i < n; ++i) {
        std::uint32_t& r = relabel[2 * cell[i] + training[i].Bit(best)];
        if (r == kNoSlot) r = next++;
        cell[i] = r;
      }
      cells = next;
      counts.assign(cells, 0);
      for (std::size_t i = 0; i < n; ++i) ++counts[cell[i]];
    }
  }
  return out;
}

void SaveHashBowBits(const HashBowBits& bits, const std::string& path) {
  bits.Check("SaveHashBowBits(" + path + ")");
  internal::BinaryWriter body;
  body.Put<std::uint32_t>(static_cast<std::uint32_t>(bits.bits_per_table));
  body.Put<std::uint32_t>(static_cast<std::uint32_t>(bits.num_tables()));
  body.PutVector(bits.positions);
  internal::WriteFileAtomically(path, internal::SealFile(kBitsMagic, kBitsVersion, body.buffer()));
}

HashBowBits LoadHashBowBits(const std::string& path) {
  const std::string content = internal::ReadFile(path);
  internal::BinaryReader in = internal::OpenSealedFile(content, path, kBitsMagic, kBitsVersion, "hashbow bits");
  HashBowBits bits;
  bits.bits_per_table = static_cast<int>(in.Get<std::uint32_t>());
  const auto tables = in.Get<std::uint32_t>();
  bits.positions = in.GetVector<std::uint16_t>();
  if (in.remaining() != 0) in.Fail("trailing bytes after the hashbow bits");
  if (bits.bits_per_table < kMinBits || bits.bits_per_table > kMaxBits || tables < 1 || tables > kMaxTables ||
      bits.positions.size() != static_cast<std::size_t>(tables) * bits.bits_per_table)
    in.Fail("bits per table / table count out of range or not matching the positions");
  try {
    bits.Check(path);
  } catch (const InvalidArgumentError& e) {
    throw FormatError(e.what());
  }
  return bits;
}

std::unique_ptr<PlaceIndex> MakeHashBowIndex(const HashBowOptions& options) {
  options.Check();
  if (options.bit_selection == HashBowBitSelection::kRandom)
    return std::make_unique<HashBowIndex>(options, RandomHashBowBits(options.bits, options.num_tables, options.seed));
  if (options.bits_file.empty()) throw InvalidArgumentError("invalid hashbow options: bit_selection trained needs bits_file");
  const HashBowBits bits = LoadHashBowBits(options.bits_file);
  if (bits.bits_per_table != options.bits || bits.num_tables() != options.num_tables)
    throw InvalidArgumentError(options.bits_file + ": holds " + std::to_string(bits.num_tables()) + " tables of " +
                               std::to_string(bits.bits_per_table) + " bits; the options ask for " + std::to_string(options.num_tables) +
                               " of " + std::to_string(options.bits));
  return MakeHashBowIndex(options, bits);
}

std::unique_ptr<PlaceIndex> MakeHashBowIndex(const HashBowOptions& options, const HashBowBits& bits) {
  options.Check();
  bits.Check("MakeHashBowIndex");
  if (options.bit_selection != HashBowBitSelection::kTrained)
    throw InvalidArgumentError("MakeHashBowIndex with explicit bits needs bit_selection trained");
  if (bits.bits_per_table != options.bits || bits.num_tables() != options.num_tables)
    throw InvalidArgumentError("MakeHashBowIndex: the bits hold " + std::to_string(bits.num_tables()) + " tables of " +
                               std::to_string(bits.bits_per_table) + " bits; the options ask for " + std::to_string(options.num_tables) +
                               " of " + std::to_string(options.bits));
  return std::make_unique<HashBowIndex>(options, bits);
}

}  // namespace loopdetect
