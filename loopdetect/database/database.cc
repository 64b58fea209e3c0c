#include "loopdetect/database.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/database/inverted_scoring.h"
#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

const char kDatabaseMagic[8] = {'L', 'D', 'D', 'B', '\r', '\n', '\x1a', '\n'};
constexpr std::uint32_t kDatabaseVersion = 1;

}  // namespace

Database::Database(std::shared_ptr<const Vocabulary> vocabulary, int direct_index_levels_up)
    : vocabulary_(std::move(vocabulary)), direct_index_levels_up_(direct_index_levels_up) {
  if (!vocabulary_ || vocabulary_->empty()) throw InvalidArgumentError("Database needs a non-empty vocabulary");
  if (direct_index_levels_up < 0 || direct_index_levels_up >= vocabulary_->levels())
    throw InvalidArgumentError("direct_index_levels_up must be in 0.." + std::to_string(vocabulary_->levels() - 1) + " (got " +
                               std::to_string(direct_index_levels_up) + ")");
  postings_.resize(vocabulary_->num_words());
}

FrameId Database::Add(const BowVector& bow, const FeatureVector& direct_index) {
  if (direct_index_.size() >= std::numeric_limits<FrameId>::max()) throw InvalidArgumentError("database is full");
  const auto frame = static_cast<FrameId>(direct_index_.size());
  std::vector<WordId> words;
  words.reserve(bow.size());
  for (const BowEntry& e : bow.entries) {
    if (e.word >= postings_.size())
      throw InvalidArgumentError("bag of words has word " + std::to_string(e.word) + " outside the vocabulary");
    postings_[e.word].push_back({frame, static_cast<float>(e.weight)});
    words.push_back(e.word);
  }
  num_postings_ += words.size();
  frame_words_.push_back(std::move(words));
  direct_index_.push_back(direct_index);
  accumulated_.push_back(0.0);
  return frame;
}

FrameId Database::Add(const std::vector<Descriptor256>& descriptors) {
  BowVector bow;
  FeatureVector fv;
  vocabulary_->Transform(descriptors, direct_index_levels_up_, &bow, &fv);
  return Add(bow, fv);
}

// One pass over the touched postings into a dense per-frame array; no per-posting bookkeeping,
// the array is scanned once afterwards (a 20k-frame scan costs less than tracking touches).
template <ScoringType S>
void Database::Accumulate(const BowVector& bow, FrameId last, double log_eps) const {
  double* acc = accumulated_.data();
  for (const BowEntry& e : bow.entries) {
    if (e.word >= postings_.size()) continue;
    const double q = e.weight;
    if (q <= 0.0) continue;
    for (const Posting& p : postings_[e.word]) {
      if (p.frame > last) break;  // postings are in frame order
      acc[p.frame] += internal::PostingTerm<S>(q, p.weight, log_eps);
    }
  }
}

std::vector<QueryResult> Database::Query(const BowVector& bow, int max_results, std::int64_t max_frame) const {
  if (max_frame < 0 || max_results <= 0 || direct_index_.empty()) return {};
  const auto last = static_cast<FrameId>(std::min<std::int64_t>(max_frame, static_cast<std::int64_t>(size()) - 1));
  const ScoringType scoring = vocabulary_->scoring();
  const double log_eps = std::log(std::numeric_limits<double>::epsilon());
  internal::WithScoring(scoring, [&](auto s) { Accumulate<decltype(s)::value>(bow, last, log_eps); });
  const double kl_constant = internal::KlConstant(scoring, bow, log_eps);
  // Every term above is non-zero for positive weights, so a zero sum means "no shared word".
  internal::BestResults best(static_cast<std::size_t>(max_results), static_cast<std::size_t>(last) + 1);
  for (FrameId f = 0; f <= last; ++f) {
    const double acc = accumulated_[f];
    if (acc == 0.0) continue;
    accumulated_[f] = 0.0;
    best.Offer({f, internal::ScoreOfSum(scoring, acc, kl_constant)});
  }
  return best.Take();
}

BowVector Database::bow(FrameId frame) const {
  BowVector bow;
  for (WordId w : frame_words_.at(frame)) {
    const auto& list = postings_[w];
    auto it = std::lower_bound(list.begin(), list.end(), frame, [](const Posting& p, FrameId f) { return p.frame < f; });
    bow.entries.push_back({w, static_cast<double>(it->weight)});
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
    db.Add(bow, fv);
  }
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
