#include "loopdetect/descriptor_vocabulary.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/random.h"
#include "loopdetect/database/inverted_scoring.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary/direct_index.h"

namespace loopdetect {

int HammingDistance(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int d = 0, i = 0;
  for (; i + 8 <= bytes; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; i < bytes; ++i) d += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return d;
}

float SquaredL2(const float* a, const float* b, int dim) {
  float s = 0.f;
  for (int i = 0; i < dim; ++i) {
    const float d = a[i] - b[i];
    s += d * d;
  }
  return s;
}

std::vector<std::uint8_t> KMajorityCentre(const std::vector<const std::uint8_t*>& rows, int width) {
  const int bytes = (width + 7) / 8;
  std::vector<std::uint8_t> centre(static_cast<std::size_t>(bytes), 0);
  if (rows.empty()) return centre;
  std::vector<int> counts(static_cast<std::size_t>(width), 0);
  for (const std::uint8_t* r : rows)
    for (int b = 0; b < width; ++b) counts[static_cast<std::size_t>(b)] += (r[b >> 3] >> (b & 7)) & 1;
  const int half = static_cast<int>((rows.size() + 1) / 2);  // ceil(n / 2), as DBoW2
  for (int b = 0; b < width; ++b)
    if (counts[static_cast<std::size_t>(b)] >= half) centre[static_cast<std::size_t>(b >> 3)] |= static_cast<std::uint8_t>(1u << (b & 7));
  return centre;
}

void DescriptorVocabularyOptions::Check() const {
  std::string errors;
  if (branching < 2) errors += " branching must be >= 2;";
  if (levels < 1) errors += " levels must be >= 1;";
  if (max_iterations < 1) errors += " max_iterations must be >= 1;";
  if (mini_batch_size < 0) errors += " mini_batch_size must be >= 0 (0 = Lloyd's iterations);";
  if (mini_batch_size > 0 && mini_batch_iterations < 1) errors += " mini_batch_iterations must be >= 1;";
  if (!errors.empty()) throw InvalidArgumentError("DescriptorVocabularyOptions:" + errors);
}

void DescriptorVocabulary::CheckKind(DescriptorKind kind, int width) const {
  if (kind != kind_ || width != width_)
    throw InvalidArgumentError("the vocabulary is for " + DescribeKind(kind_, width_) + " descriptors, got " + DescribeKind(kind, width) + " descriptors");
}

const std::uint8_t* DescriptorVocabulary::binary_centre(NodeId node) const { return bytes_.data() + static_cast<std::size_t>(node) * ((width_ + 7) / 8); }
const float* DescriptorVocabulary::float_centre(NodeId node) const { return floats_.data() + static_cast<std::size_t>(node) * width_; }

// Training state: every training row flat, one node split at a time in breadth-first order (so
// that the children of a node are contiguous and the numbering does not depend on threads).
class DescriptorVocabularyTrainer {
 public:
  DescriptorVocabularyTrainer(const std::vector<DescriptorSet>& images, const DescriptorVocabularyOptions& options) : o_(options) {
    options.Check();
    bool first = true;
    for (const DescriptorSet& s : images) {
      if (s.empty()) continue;
      if (first) {
        v_.kind_ = s.kind;
        v_.width_ = s.width;
        first = false;
      } else if (s.kind != v_.kind_ || s.width != v_.width_) {
        throw InvalidArgumentError("DescriptorVocabulary::Train: training images mix " + DescribeKind(v_.kind_, v_.width_) + " and " +
                                   DescribeKind(s.kind, s.width) + " descriptors");
      }
      for (std::size_t i = 0; i < s.size(); ++i) {
        if (s.binary()) binary_.push_back(s.binary_row(i));
        else float_.push_back(s.float_row(i));
      }
    }
    if (first) throw InvalidArgumentError("DescriptorVocabulary::Train: no descriptors to train on");
    v_.branching_ = options.branching;
    v_.levels_ = options.levels;
    v_.weighting_ = options.weighting;
    v_.scoring_ = options.scoring;
    row_bytes_ = (v_.width_ + 7) / 8;
  }

  DescriptorVocabulary Run(const std::vector<DescriptorSet>& images) {
    const std::size_t n = binary() ? binary_.size() : float_.size();
    std::vector<std::uint32_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = static_cast<std::uint32_t>(i);
    NewNode(std::vector<std::uint8_t>(static_cast<std::size_t>(row_bytes_), 0), std::vector<float>(static_cast<std::size_t>(v_.width_), 0.f));
    struct Pending {
      NodeId node;
      std::vector<std::uint32_t> rows;
      int depth;
    };
    std::deque<Pending> queue;
    queue.push_back({0, std::move(all), 0});
    while (!queue.empty()) {
      Pending p = std::move(queue.front());
      queue.pop_front();
      if (p.depth == o_.levels || p.rows.size() <= 1) {
        MakeLeaf(p.node);
        continue;
      }
      std::vector<std::vector<std::uint32_t>> clusters = Cluster(p.rows, internal::DeriveSeed(o_.seed, p.node));
      if (clusters.size() <= 1) {  // all rows identical: nothing to split
        MakeLeaf(p.node);
        continue;
      }
      v_.first_child_[p.node] = static_cast<std::uint32_t>(v_.first_child_.size());
      v_.num_children_[p.node] = static_cast<std::uint32_t>(clusters.size());
      for (std::vector<std::uint32_t>& c : clusters) {
        const NodeId child = NewNode(BinaryCentre(c), FloatCentre(c));
        queue.push_back({child, std::move(c), p.depth + 1});
      }
    }
    // IDF from the training images; a word no training image reaches counts as seen once.
    const double num_images = static_cast<double>(std::count_if(images.begin(), images.end(), [](const DescriptorSet& s) { return !s.empty(); }));
    std::vector<int> images_with(v_.word_node_.size(), 0);
    std::vector<char> seen(v_.word_node_.size(), 0);
    for (const DescriptorSet& s : images) {
      std::fill(seen.begin(), seen.end(), 0);
      for (std::size_t i = 0; i < s.size(); ++i) {
        const WordId w = s.binary() ? v_.Quantize(s.binary_row(i)) : v_.Quantize(s.float_row(i));
        if (!seen[w]) {
          seen[w] = 1;
          ++images_with[w];
        }
      }
    }
    v_.idf_.resize(v_.word_node_.size());
    for (std::size_t w = 0; w < v_.idf_.size(); ++w) v_.idf_[w] = std::log(num_images / std::max(1, images_with[w]));
    return std::move(v_);
  }

 private:
  bool binary() const { return IsBinary(v_.kind_); }

  NodeId NewNode(const std::vector<std::uint8_t>& bytes, const std::vector<float>& floats) {
    const NodeId id = static_cast<NodeId>(v_.first_child_.size());
    v_.first_child_.push_back(0);
    v_.num_children_.push_back(0);
    v_.word_of_node_.push_back(-1);
    if (binary()) v_.bytes_.insert(v_.bytes_.end(), bytes.begin(), bytes.end());
    else v_.floats_.insert(v_.floats_.end(), floats.begin(), floats.end());
    return id;
  }
  void MakeLeaf(NodeId node) {
    v_.word_of_node_[node] = static_cast<std::int64_t>(v_.word_node_.size());
    v_.word_node_.push_back(node);
  }

  std::vector<std::uint8_t> BinaryCentre(const std::vector<std::uint32_t>& rows) const {
    if (!binary()) return {};
    std::vector<const std::uint8_t*> ptrs;
    for (std::uint32_t r : rows) ptrs.push_back(binary_[r]);
    return KMajorityCentre(ptrs, v_.width_);
  }
  std::vector<float> FloatCentre(const std::vector<std::uint32_t>& rows) const {
    if (binary()) return {};
    std::vector<double> sum(static_cast<std::size_t>(v_.width_), 0.0);
    for (std::uint32_t r : rows)
      for (int d = 0; d < v_.width_; ++d) sum[static_cast<std::size_t>(d)] += float_[r][d];
    std::vector<float> c(static_cast<std::size_t>(v_.width_));
    for (int d = 0; d < v_.width_; ++d) c[static_cast<std::size_t>(d)] = static_cast<float>(sum[static_cast<std::size_t>(d)] / static_cast<double>(rows.size()));
    return c;
  }
  // Distance between row r and centre c (binary: Hamming; float: squared L2).
  double Distance(std::uint32_t r, const std::vector<std::uint8_t>& bc, const std::vector<float>& fc) const {
    return binary() ? HammingDistance(binary_[r], bc.data(), row_bytes_) : SquaredL2(float_[r], fc.data(), v_.width_);
  }

  // Centres of one node's k-means: binary rows (row_bytes_ each) or float rows (width each).
  struct Centres {
    std::vector<std::vector<std::uint8_t>> binary;
    std::vector<std::vector<float>> floats;
    std::size_t size() const { return binary.size() + floats.size(); }
  };
  static const std::vector<std::uint8_t>& NoBytes() {
    static const std::vector<std::uint8_t> none;
    return none;
  }
  static const std::vector<float>& NoFloats() {
    static const std::vector<float> none;
    return none;
  }
  double Distance(std::uint32_t r, const Centres& centres, std::size_t c) const {
    return binary() ? Distance(r, centres.binary[c], NoFloats()) : Distance(r, NoBytes(), centres.floats[c]);
  }
  std::uint32_t Nearest(std::uint32_t r, const Centres& centres) const {
    std::uint32_t best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < centres.size(); ++c) {
      const double d = Distance(r, centres, c);
      if (d < best_d) {
        best_d = d;
        best = static_cast<std::uint32_t>(c);
      }
    }
    return best;
  }

  // k-means++ seeding (D^2 sampling; for Hamming too) of at most k centres among `rows`.
  Centres SeedCentres(const std::vector<std::uint32_t>& rows, internal::Random& random) const {
    Centres centres;
    auto add_centre = [&](std::uint32_t r) {
      if (binary()) centres.binary.emplace_back(binary_[r], binary_[r] + row_bytes_);
      else centres.floats.emplace_back(float_[r], float_[r] + v_.width_);
    };
    add_centre(rows[random.Below(rows.size())]);
    std::vector<double> nearest(rows.size(), std::numeric_limits<double>::infinity());
    for (int c = 1; c < o_.branching; ++c) {
      double total = 0.0;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        double d = Distance(rows[i], centres, static_cast<std::size_t>(c - 1));
        if (binary()) d *= d;
        nearest[i] = std::min(nearest[i], d);
        total += nearest[i];
      }
      if (!(total > 0.0)) break;  // every row equals a centre
      double target = random.Uniform() * total;
      std::size_t pick = rows.size() - 1;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        target -= nearest[i];
        if (target < 0.0 && nearest[i] > 0.0) {
          pick = i;
          break;
        }
      }
      while (nearest[pick] == 0.0) --pick;  // the rounding fallback must not repeat a centre
      add_centre(rows[pick]);
    }
    return centres;
  }

  // Lloyd iterations from `centres` until no assignment changes (at most max_iterations).
  std::vector<std::uint32_t> Lloyd(const std::vector<std::uint32_t>& rows, Centres& centres) const {
    std::vector<std::uint32_t> assignment(rows.size(), std::numeric_limits<std::uint32_t>::max());
    for (int iteration = 0; iteration < o_.max_iterations; ++iteration) {
      bool changed = false;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        const std::uint32_t best = Nearest(rows[i], centres);
        if (assignment[i] != best) changed = true;
        assignment[i] = best;
      }
      if (!changed) break;
      for (std::size_t c = 0; c < centres.size(); ++c) {
        std::vector<std::uint32_t> members;
        for (std::size_t i = 0; i < rows.size(); ++i)
          if (assignment[i] == c) members.push_back(rows[i]);
        if (members.empty()) continue;  // keeps its centre; dropped below if it stays empty
        if (binary()) centres.binary[c] = BinaryCentre(members);
        else centres.floats[c] = FloatCentre(members);
      }
    }
    return assignment;
  }

  // Mini-batch k-means from `centres` (see DescriptorVocabularyOptions::mini_batch_size), then
  // every row's nearest centre.
  std::vector<std::uint32_t> MiniBatch(const std::vector<std::uint32_t>& rows, Centres& centres, internal::Random& random) const {
    const std::size_t k = centres.size();
    std::vector<double> seen(k, 1.0);  // the seed row counts as the first one seen
    // Binary centres move as per-bit frequencies (the k-majority rule's counts, as a running mean).
    std::vector<std::vector<double>> bits;
    if (binary()) {
      bits.assign(k, std::vector<double>(static_cast<std::size_t>(v_.width_), 0.0));
      for (std::size_t c = 0; c < k; ++c)
        for (int b = 0; b < v_.width_; ++b) bits[c][static_cast<std::size_t>(b)] = (centres.binary[c][static_cast<std::size_t>(b >> 3)] >> (b & 7)) & 1;
    }
    std::vector<std::uint32_t> batch(static_cast<std::size_t>(o_.mini_batch_size)), nearest(batch.size());
    for (int iteration = 0; iteration < o_.mini_batch_iterations; ++iteration) {
      for (std::size_t i = 0; i < batch.size(); ++i) batch[i] = rows[random.Below(rows.size())];
      for (std::size_t i = 0; i < batch.size(); ++i) nearest[i] = Nearest(batch[i], centres);  // against the batch's start
      for (std::size_t i = 0; i < batch.size(); ++i) {
        const std::size_t c = nearest[i];
        seen[c] += 1.0;
        const double eta = 1.0 / seen[c];
        if (binary()) {
          std::vector<std::uint8_t>& centre = centres.binary[c];
          const std::uint8_t* row = binary_[batch[i]];
          for (int b = 0; b < v_.width_; ++b) {
            double& f = bits[c][static_cast<std::size_t>(b)];
            f += eta * (((row[b >> 3] >> (b & 7)) & 1) - f);
            const auto mask = static_cast<std::uint8_t>(1u << (b & 7));
            if (f >= 0.5) centre[static_cast<std::size_t>(b >> 3)] |= mask;
            else centre[static_cast<std::size_t>(b >> 3)] &= static_cast<std::uint8_t>(~mask);
          }
        } else {
          std::vector<float>& centre = centres.floats[c];
          const float* row = float_[batch[i]];
          for (int d = 0; d < v_.width_; ++d)
            centre[static_cast<std::size_t>(d)] += static_cast<float>(eta * (row[d] - centre[static_cast<std::size_t>(d)]));
        }
      }
    }
    std::vector<std::uint32_t> assignment(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) assignment[i] = Nearest(rows[i], centres);
    return assignment;
  }

  // k-means on `rows`: k-means++ seeding from `seed`, then Lloyd's or mini-batch iterations; the
  // non-empty clusters in centre order. At most k clusters; fewer when rows are few or duplicated.
  std::vector<std::vector<std::uint32_t>> Cluster(const std::vector<std::uint32_t>& rows, std::uint64_t seed) const {
    const int k = o_.branching;
    if (static_cast<int>(rows.size()) <= k) {  // each row its own cluster, as DBoW2
      std::vector<std::vector<std::uint32_t>> out;
      for (std::uint32_t r : rows) out.push_back({r});
      return out;
    }
    internal::Random random(seed);
    const std::size_t sample_size = std::max<std::size_t>(3 * static_cast<std::size_t>(k), static_cast<std::size_t>(o_.mini_batch_size));
    const bool mini_batch = o_.mini_batch_size > 0 && rows.size() > sample_size;
    std::vector<std::uint32_t> assignment;
    Centres centres;
    if (mini_batch) {
      // The seeding sample: a partial Fisher-Yates shuffle of the rows.
      std::vector<std::uint32_t> sample = rows;
      for (std::size_t i = 0; i < sample_size; ++i) std::swap(sample[i], sample[i + random.Below(sample.size() - i)]);
      sample.resize(sample_size);
      centres = SeedCentres(sample, random);
      assignment = MiniBatch(rows, centres, random);
    } else {
      centres = SeedCentres(rows, random);
      assignment = Lloyd(rows, centres);
    }
    std::vector<std::vector<std::uint32_t>> out(centres.size());
    for (std::size_t i = 0; i < rows.size(); ++i) out[assignment[i]].push_back(rows[i]);
    out.erase(std::remove_if(out.begin(), out.end(), [](const std::vector<std::uint32_t>& c) { return c.empty(); }), out.end());
    return out;
  }

  DescriptorVocabularyOptions o_;
  DescriptorVocabulary v_;
  int row_bytes_ = 0;
  std::vector<const std::uint8_t*> binary_;
  std::vector<const float*> float_;
};

DescriptorVocabulary DescriptorVocabulary::Train(const std::vector<DescriptorSet>& images, const DescriptorVocabularyOptions& options) {
  DescriptorVocabularyTrainer trainer(images, options);
  return trainer.Run(images);
}

template <typename Row, typename Distance>
WordId DescriptorVocabulary::Descend(Row row, Distance distance, int target_depth, NodeId* node_at_depth) const {
  NodeId node = 0;
  int depth = 0;
  while (word_of_node_[node] < 0) {
    const NodeId first = first_child_[node];
    NodeId best = first;
    auto best_d = distance(row, first);
    for (NodeId c = first + 1; c < first + num_children_[node]; ++c) {
      const auto d = distance(row, c);
      if (d < best_d) {
        best_d = d;
        best = c;
      }
    }
    node = best;
    if (++depth <= target_depth && node_at_depth) *node_at_depth = node;
  }
  return static_cast<WordId>(word_of_node_[node]);
}

WordId DescriptorVocabulary::Quantize(const std::uint8_t* binary_row) const {
  const int bytes = (width_ + 7) / 8;
  return Descend(binary_row, [&](const std::uint8_t* r, NodeId n) { return HammingDistance(r, binary_centre(n), bytes); }, 0, nullptr);
}

WordId DescriptorVocabulary::Quantize(const float* float_row) const {
  return Descend(float_row, [&](const float* r, NodeId n) { return SquaredL2(r, float_centre(n), width_); }, 0, nullptr);
}

BowVector DescriptorVocabulary::Transform(const DescriptorSet& descriptors) const {
  BowVector bow;
  if (descriptors.empty()) return bow;
  CheckKind(descriptors.kind, descriptors.width);
  TransformRows(
      descriptors.size(), [&](std::size_t i) { return descriptors.binary_row(i); }, [&](std::size_t i) { return descriptors.float_row(i); }, 0,
      &bow, nullptr);
  return bow;
}

void DescriptorVocabulary::Transform(const Features& features, int levels_up, BowVector* bow, FeatureVector* direct_index) const {
  if (levels_up < 0 || levels_up >= levels_)
    throw InvalidArgumentError("direct index levels up must be in 0.." + std::to_string(levels_ - 1) + " (got " + std::to_string(levels_up) + ")");
  bow->entries.clear();
  if (direct_index) *direct_index = FeatureVector{};
  if (features.empty()) return;
  CheckKind(features.kind, features.width);
  if (features.orb())
    throw InvalidArgumentError("the vocabulary is for " + DescribeKind(kind_, width_) + " descriptors, got orb (256-bit binary) descriptors");
  TransformRows(
      features.size(), [&](std::size_t i) { return features.binary_row(i); }, [&](std::size_t i) { return features.float_row(i); }, levels_up,
      bow, direct_index);
}

template <typename BinaryRow, typename FloatRow>
void DescriptorVocabulary::TransformRows(std::size_t rows, BinaryRow binary_row, FloatRow float_row, int levels_up, BowVector* bow,
                                         FeatureVector* direct_index) const {
  const int bytes = (width_ + 7) / 8;
  const int target_depth = levels_ - levels_up;
  std::vector<WordId> words;
  words.reserve(rows);
  std::vector<std::pair<NodeId, std::uint32_t>> node_features;
  for (std::size_t i = 0; i < rows; ++i) {
    NodeId node = 0;
    const WordId word = binary()
        ? Descend(binary_row(i), [&](const std::uint8_t* r, NodeId n) { return HammingDistance(r, binary_centre(n), bytes); }, target_depth, &node)
        : Descend(float_row(i), [&](const float* r, NodeId n) { return SquaredL2(r, float_centre(n), width_); }, target_depth, &node);
    const double w = (weighting_ == WeightingType::kTfIdf || weighting_ == WeightingType::kIdf) ? idf_[word] : 1.0;
    if (w <= 0.0) continue;  // as DBoW2: a word in every training image carries no information
    words.push_back(word);
    if (direct_index) node_features.emplace_back(node, static_cast<std::uint32_t>(i));
  }
  std::sort(words.begin(), words.end());
  const bool accumulate = weighting_ == WeightingType::kTfIdf || weighting_ == WeightingType::kTf;  // as DBoW2
  for (std::size_t i = 0; i < words.size();) {
    std::size_t j = i;
    while (j < words.size() && words[j] == words[i]) ++j;
    const double w = (weighting_ == WeightingType::kTfIdf || weighting_ == WeightingType::kIdf) ? idf_[words[i]] : 1.0;
    bow->entries.push_back({words[i], accumulate ? w * static_cast<double>(j - i) : w});
    i = j;
  }
  Normalize(RequiredNorm(scoring_), bow);
  if (direct_index) internal::BuildDirectIndex(&node_features, direct_index);
}

std::string DescriptorVocabulary::Description() const {
  return DescribeKind(kind_, width_) + ", k=" + std::to_string(branching_) + ", L=" + std::to_string(levels_) + ", " +
         std::to_string(num_words()) + " words, " + ToString(weighting_) + ", " + ToString(scoring_);
}

namespace {
constexpr char kMagic[4] = {'L', 'D', 'K', 'V'};
constexpr std::uint32_t kVersion = 1;
}  // namespace

void DescriptorVocabulary::Serialize(internal::BinaryWriter* out) const {
  internal::BinaryWriter& w = *out;
  w.PutBytes(kMagic, 4);
  w.Put<std::uint32_t>(kVersion);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(kind_));
  w.Put<std::int32_t>(width_);
  w.Put<std::int32_t>(branching_);
  w.Put<std::int32_t>(levels_);
  w.Put<std::int32_t>(static_cast<std::int32_t>(weighting_));
  w.Put<std::int32_t>(static_cast<std::int32_t>(scoring_));
  w.PutVector(first_child_);
  w.PutVector(num_children_);
  w.PutVector(word_of_node_);
  w.PutVector(word_node_);
  w.PutVector(bytes_);
  w.PutVector(floats_);
  w.PutVector(idf_);
}

std::uint64_t DescriptorVocabulary::checksum() const {
  internal::BinaryWriter w;
  Serialize(&w);
  return internal::Hash64(w.buffer().data(), w.buffer().size());
}

void DescriptorVocabulary::Save(const std::string& path) const {
  internal::BinaryWriter w;
  Serialize(&w);
  const std::uint64_t sum = internal::Hash64(w.buffer().data(), w.buffer().size());
  w.Put<std::uint64_t>(sum);
  internal::WriteFileAtomically(path, w.buffer());
}

DescriptorVocabulary DescriptorVocabulary::Load(const std::string& path) {
  const std::string data = internal::ReadFile(path);
  auto fail = [&](const std::string& what) -> void { throw FormatError(path + ": " + what + " (descriptor vocabulary file)"); };
  if (data.size() < 16 || std::memcmp(data.data(), kMagic, 4) != 0) fail("not a descriptor vocabulary (no LDKV magic)");
  std::uint64_t stored;
  std::memcpy(&stored, data.data() + data.size() - 8, 8);
  internal::BinaryReader r(data.data(), data.size() - 8, path);
  char magic[4];
  r.GetBytes(magic, 4);
  const auto version = r.Get<std::uint32_t>();
  if (version != kVersion) fail("version " + std::to_string(version) + ", this build reads version " + std::to_string(kVersion));
  if (internal::Hash64(data.data(), data.size() - 8) != stored) fail("checksum mismatch (corrupt or truncated)");
  DescriptorVocabulary v;
  const auto kind = r.Get<std::uint32_t>();
  if (kind > static_cast<std::uint32_t>(DescriptorKind::kLearned)) fail("unknown descriptor kind " + std::to_string(kind));
  v.kind_ = static_cast<DescriptorKind>(kind);
  v.width_ = r.Get<std::int32_t>();
  v.branching_ = r.Get<std::int32_t>();
  v.levels_ = r.Get<std::int32_t>();
  v.weighting_ = static_cast<WeightingType>(r.Get<std::int32_t>());
  v.scoring_ = static_cast<ScoringType>(r.Get<std::int32_t>());
  v.first_child_ = r.GetVector<std::uint32_t>();
  v.num_children_ = r.GetVector<std::uint32_t>();
  v.word_of_node_ = r.GetVector<std::int64_t>();
  v.word_node_ = r.GetVector<NodeId>();
  v.bytes_ = r.GetVector<std::uint8_t>();
  v.floats_ = r.GetVector<float>();
  v.idf_ = r.GetVector<double>();
  if (r.remaining() != 0) fail("trailing bytes");
  const std::size_t nodes = v.first_child_.size();
  if (v.width_ < 1 || nodes == 0 || v.num_children_.size() != nodes || v.word_of_node_.size() != nodes || v.idf_.size() != v.word_node_.size() ||
      (IsBinary(v.kind_) ? v.bytes_.size() != nodes * static_cast<std::size_t>((v.width_ + 7) / 8) : v.floats_.size() != nodes * static_cast<std::size_t>(v.width_)))
    fail("inconsistent sizes");
  for (std::size_t n = 0; n < nodes; ++n) {
    if (v.word_of_node_[n] < 0 && (v.num_children_[n] == 0 || std::uint64_t{v.first_child_[n]} + v.num_children_[n] > nodes || v.first_child_[n] <= n))
      fail("bad tree at node " + std::to_string(n));
    if (v.word_of_node_[n] >= static_cast<std::int64_t>(v.word_node_.size())) fail("bad word at node " + std::to_string(n));
  }
  return v;
}

FrameId DescriptorDatabase::Add(const BowVector& bow) {
  const FrameId id = static_cast<FrameId>(frames_.size());
  for (const BowEntry& e : bow.entries) {
    if (e.word >= postings_.size()) postings_.resize(e.word + 1);
    postings_[e.word].push_back({id, e.weight});
  }
  num_postings_ += bow.entries.size();
  frames_.push_back(bow);
  accumulated_.push_back(0.0);
  return id;
}

std::vector<QueryResult> DescriptorDatabase::Query(const BowVector& bow, int max_results, std::int64_t max_frame) const {
  if (max_frame < 0 || max_results == 0 || frames_.empty()) return {};
  const auto last = static_cast<FrameId>(std::min<std::int64_t>(max_frame, static_cast<std::int64_t>(frames_.size()) - 1));
  const double log_eps = std::log(std::numeric_limits<double>::epsilon());
  // Each shared word adds its term to the frame's accumulator (the cost is the postings the
  // query's words hold), then the frames with a sum are scored and the best kept.
  internal::WithScoring(scoring_, [&](auto scoring) {
    constexpr ScoringType kScoring = decltype(scoring)::value;
    for (const BowEntry& e : bow.entries) {
      if (e.word >= postings_.size()) continue;
      for (const Posting& p : postings_[e.word]) {
        if (p.frame > last) break;
        accumulated_[p.frame] += internal::PostingTerm<kScoring>(e.weight, p.weight, log_eps);
      }
    }
  });
  const double kl_constant = internal::KlConstant(scoring_, bow, log_eps);
  const std::size_t k = max_results < 0 ? static_cast<std::size_t>(last) + 1 : static_cast<std::size_t>(max_results);
  internal::BestResults best(k, static_cast<std::size_t>(last) + 1);
  for (FrameId f = 0; f <= last; ++f) {
    const double sum = accumulated_[f];
    if (sum == 0.0) continue;  // no shared word (every term is non-zero for positive weights)
    accumulated_[f] = 0.0;
    const double score = internal::ScoreOfSum(scoring_, sum, kl_constant);
    if (score > 0.0) best.Offer({f, score});
  }
  return best.Take();
}

}  // namespace loopdetect
