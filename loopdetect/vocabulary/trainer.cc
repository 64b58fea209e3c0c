// Hierarchical k-means++ training over binary descriptors, level by level (breadth-first), so
// that the node list is built directly in the flat breadth-first layout the vocabulary uses.
// Parallelism: a level with few nodes splits each node's assignment step across threads; a level
// with many nodes clusters whole nodes in parallel. Each node draws from its own random stream
// (derived from the seed and its position in the tree), so the result is the same for any
// thread count.
#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <mutex>

#include "loopdetect/core/parallel.h"
#include "loopdetect/core/random.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"

namespace loopdetect {
namespace {

using internal::Random;

// Bitwise-majority accumulator: counts set bits per position, 32 table look-ups per descriptor
// (one per byte, each adding 8 one-byte lanes) instead of 256 bit tests.
class BitCounter {
 public:
  void Add(const Descriptor256& d) {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(d.words.data());
    for (int b = 0; b < 32; ++b) lanes_[b] += kSpread[bytes[b]];
    if (++pending_ == 255) Flush();
    ++count_;
  }
  // Bit i is set when at least half of the descriptors (rounded up) have it: DBoW2's mean.
  Descriptor256 Majority() {
    Flush();
    Descriptor256 out;
    const std::uint64_t threshold = (count_ + 1) / 2;
    for (int i = 0; i < 256; ++i) {
      if (count_ > 0 && counts_[i] >= threshold) out.SetBit(i);
    }
    return out;
  }
  std::uint64_t count() const { return count_; }

 private:
  void Flush() {
    for (int b = 0; b < 32; ++b) {
      for (int bit = 0; bit < 8; ++bit) counts_[b * 8 + bit] += (lanes_[b] >> (8 * bit)) & 0xff;
      lanes_[b] = 0;
    }
    pending_ = 0;
  }
  static const std::array<std::uint64_t, 256> kSpread;
  std::array<std::uint64_t, 32> lanes_{};
  std::array<std::uint64_t, 256> counts_{};
  int pending_ = 0;
  std::uint64_t count_ = 0;
};

const std::array<std::uint64_t, 256> BitCounter::kSpread = [] {
  std::array<std::uint64_t, 256> t{};
  for (int v = 0; v < 256; ++v)
    for (int bit = 0; bit < 8; ++bit)
      if (v & (1 << bit)) t[v] |= std::uint64_t{1} << (8 * bit);
  return t;
}();

struct TrainNode {
  NodeId parent = 0;
  Descriptor256 centre;
  std::uint64_t seed = 0;
  std::vector<std::uint32_t> members;  // indices into the flat training set; freed once split
  NodeId first_child = 0;
  std::uint16_t child_count = 0;
};

struct Cluster {
  Descriptor256 centre;
  std::vector<std::uint32_t> members;
};

class Trainer {
 public:
  Trainer(const std::vector<Descriptor256>& data, const VocabularyTrainOptions& options)
      : data_(data), options_(options), threads_(internal::ResolveThreads(options.num_threads)) {}

  // Splits `members` into at most k clusters (fewer when there are fewer distinct descriptors).
  std::vector<Cluster> Split(const std::vector<std::uint32_t>& members, std::uint64_t seed, int threads) const {
    const int k = options_.branching;
    std::vector<Cluster> clusters;
    std::vector<Descriptor256> distinct;
    if (AtMostKDistinct(members, k, &distinct)) {
      for (const Descriptor256& d : distinct) clusters.push_back({d, {}});
      Assign(members, &clusters, threads, nullptr);
      return clusters;
    }
    std::vector<Descriptor256> centres = SeedKMeansPlusPlus(members, k, seed);
    std::vector<std::uint8_t> assignment(members.size(), 0xff);
    for (int iteration = 0; iteration < options_.max_iterations; ++iteration) {
      const bool changed = AssignIndices(members, centres, &assignment, threads);
      if (!changed && iteration > 0) break;
      std::vector<BitCounter> counters(centres.size());
      for (std::size_t i = 0; i < members.size(); ++i) counters[assignment[i]].Add(data_[members[i]]);
      for (std::size_t c = 0; c < centres.size(); ++c) {
        if (counters[c].count() > 0) centres[c] = counters[c].Majority();  // empty: keep the old centre
      }
    }
    for (const Descriptor256& c : centres) clusters.push_back({c, {}});
    Assign(members, &clusters, threads, &assignment);
    clusters.erase(std::remove_if(clusters.begin(), clusters.end(), [](const Cluster& c) { return c.members.empty(); }),
                   clusters.end());
    return clusters;
  }

 private:
  bool AtMostKDistinct(const std::vector<std::uint32_t>& members, int k, std::vector<Descriptor256>* distinct) const {
    for (std::uint32_t m : members) {
      const Descriptor256& d = data_[m];
      if (std::find(distinct->begin(), distinct->end(), d) == distinct->end()) {
        if (static_cast<int>(distinct->size()) == k) return false;
        distinct->push_back(d);
      }
    }
    return true;
  }

  // k-means++: first centre uniform, then each next with probability proportional to D^2.
  std::vector<Descriptor256> SeedKMeansPlusPlus(const std::vector<std::uint32_t>& members, int k, std::uint64_t seed) const {
    Random rng(seed);
    std::vector<Descriptor256> centres;
    centres.push_back(data_[members[rng.Below(members.size())]]);
    std::vector<double> min_d2(members.size());
    for (std::size_t i = 0; i < members.size(); ++i) {
      const double d = HammingDistance(data_[members[i]], centres[0]);
      min_d2[i] = d * d;
    }
    while (static_cast<int>(centres.size()) < k) {
      double total = 0.0;
      for (double v : min_d2) total += v;
      if (total <= 0.0) break;  // every descriptor coincides with a centre
      const double target = rng.Uniform() * total;
      double cumulative = 0.0;
      std::size_t pick = members.size() - 1;
      for (std::size_t i = 0; i < members.size(); ++i) {
        cumulative += min_d2[i];
        if (cumulative > target) {
          pick = i;
          break;
        }
      }
      centres.push_back(data_[members[pick]]);
      for (std::size_t i = 0; i < members.size(); ++i) {
        const double d = HammingDistance(data_[members[i]], centres.back());
        min_d2[i] = std::min(min_d2[i], d * d);
      }
    }
    return centres;
  }

  static int Nearest(const Descriptor256& d, const std::vector<Descriptor256>& centres) {
    int best = 0, best_distance = INT_MAX;
    for (std::size_t c = 0; c < centres.size(); ++c) {
      const int distance = HammingDistance(d, centres[c]);
      if (distance < best_distance) {
        best_distance = distance;
        best = static_cast<int>(c);
      }
    }
    return best;
  }

  bool AssignIndices(const std::vector<std::uint32_t>& members, const std::vector<Descriptor256>& centres,
                     std::vector<std::uint8_t>* assignment, int threads) const {
    std::atomic<bool> changed{false};
    internal::ParallelForChunks(members.size(), threads, 8192, [&](std::size_t begin, std::size_t end) {
      bool local = false;
      for (std::size_t i = begin; i < end; ++i) {
        const auto c = static_cast<std::uint8_t>(Nearest(data_[members[i]], centres));
        local |= (*assignment)[i] != c;
        (*assignment)[i] = c;
      }
      if (local) changed = true;
    });
    return changed;
  }

  void Assign(const std::vector<std::uint32_t>& members, std::vector<Cluster>* clusters, int threads,
              std::vector<std::uint8_t>* assignment) const {
    std::vector<Descriptor256> centres;
    for (const Cluster& c : *clusters) centres.push_back(c.centre);
    std::vector<std::uint8_t> local(members.size(), 0xff);
    if (!assignment) assignment = &local;
    AssignIndices(members, centres, assignment, threads);
    for (std::size_t i = 0; i < members.size(); ++i) (*clusters)[(*assignment)[i]].members.push_back(members[i]);
  }

  const std::vector<Descriptor256>& data_;
  const VocabularyTrainOptions& options_;
  const int threads_;

 public:
  int threads() const { return threads_; }
};

}  // namespace

void VocabularyTrainOptions::Check() const {
  std::string errors;
  if (branching < 2 || branching > 255) errors += " branching must be in 2..255 (got " + std::to_string(branching) + ");";
  if (levels < 1 || levels > 16) errors += " levels must be in 1..16 (got " + std::to_string(levels) + ");";
  if (max_iterations < 1) errors += " max_iterations must be >= 1;";
  if (num_threads < 0) errors += " num_threads must be >= 0;";
  if (!errors.empty()) throw InvalidArgumentError("invalid vocabulary training options:" + errors);
}

Vocabulary Vocabulary::Train(const std::vector<std::vector<Descriptor256>>& images, const VocabularyTrainOptions& options,
                             const TrainProgress& progress) {
  options.Check();
  std::vector<Descriptor256> data;
  for (const auto& image : images) data.insert(data.end(), image.begin(), image.end());
  if (data.empty()) throw InvalidArgumentError("cannot train a vocabulary: no training descriptors");
  if (data.size() >= (1ull << 32) - 1) throw InvalidArgumentError("cannot train a vocabulary: more than 2^32 descriptors");
  Trainer trainer(data, options);

  std::vector<TrainNode> nodes(1);
  nodes[0].seed = options.seed;
  nodes[0].members.resize(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) nodes[0].members[i] = static_cast<std::uint32_t>(i);
  std::size_t level_begin = 0, level_end = 1;
  std::mutex progress_mutex;
  std::size_t done = 0;
  const std::size_t total = data.size() * static_cast<std::size_t>(options.levels);
  for (int level = 0; level < options.levels && level_begin < level_end; ++level) {
    // Cluster every node of this level; children are appended afterwards in node order.
    const std::size_t count = level_end - level_begin;
    std::vector<std::vector<Cluster>> splits(count);
    const bool parallel_inside = count < static_cast<std::size_t>(trainer.threads()) * 4;
    internal::ParallelForChunks(count, parallel_inside ? 1 : trainer.threads(), 1, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        TrainNode& node = nodes[level_begin + i];
        if (node.members.size() > 1) {
          splits[i] = trainer.Split(node.members, node.seed, parallel_inside ? trainer.threads() : 1);
          if (splits[i].size() < 2 && node.members.size() > 0) splits[i].clear();  // all identical: a leaf
        }
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          done += node.members.size();
          progress(done, total);
        }
      }
    });
    for (std::size_t i = 0; i < count; ++i) {
      const NodeId id = static_cast<NodeId>(level_begin + i);
      nodes[id].first_child = splits[i].empty() ? 0 : static_cast<NodeId>(nodes.size());
      nodes[id].child_count = static_cast<std::uint16_t>(splits[i].size());
      for (std::size_t c = 0; c < splits[i].size(); ++c) {
        TrainNode child;
        child.parent = id;
        child.centre = splits[i][c].centre;
        child.seed = internal::DeriveSeed(nodes[id].seed, c);
        child.members = std::move(splits[i][c].members);
        nodes.push_back(std::move(child));
      }
      std::vector<std::uint32_t>().swap(nodes[id].members);
    }
    level_begin = level_end;
    level_end = nodes.size();
  }

  Vocabulary v;
  VocabularyAccess::branching(v) = options.branching;
  VocabularyAccess::levels(v) = options.levels;
  VocabularyAccess::weighting(v) = options.weighting;
  VocabularyAccess::scoring(v) = options.scoring;
  auto& node_word = VocabularyAccess::node_word(v);
  auto& word_node = VocabularyAccess::word_node(v);
  for (const TrainNode& node : nodes) {
    VocabularyAccess::descriptors(v).push_back(node.centre);
    VocabularyAccess::parent(v).push_back(node.parent);
    VocabularyAccess::first_child(v).push_back(node.first_child);
    VocabularyAccess::child_count(v).push_back(node.child_count);
    if (node.child_count == 0) {
      node_word.push_back(static_cast<WordId>(word_node.size()));
      word_node.push_back(static_cast<NodeId>(node_word.size() - 1));
    } else {
      node_word.push_back(kNoWord);
    }
  }
  nodes.clear();
  nodes.shrink_to_fit();

  // Weights as DBoW2 sets them: the IDF counts come from walking the finished tree.
  auto& weights = VocabularyAccess::word_weight(v);
  weights.assign(word_node.size(), 1.0);
  VocabularyAccess::Validate(v, "trained vocabulary");
  if (options.weighting == WeightingType::kTfIdf || options.weighting == WeightingType::kIdf) {
    std::vector<std::vector<WordId>> image_words(images.size());
    internal::ParallelForChunks(images.size(), trainer.threads(), 16, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        for (const Descriptor256& d : images[i]) image_words[i].push_back(v.TransformOne(d));
        std::sort(image_words[i].begin(), image_words[i].end());
        image_words[i].erase(std::unique(image_words[i].begin(), image_words[i].end()), image_words[i].end());
      }
    });
    std::vector<std::uint32_t> images_with_word(word_node.size(), 0);
    for (const auto& words : image_words)
      for (WordId w : words) ++images_with_word[w];
    const double num_images = static_cast<double>(images.size());
    for (std::size_t w = 0; w < weights.size(); ++w)
      weights[w] = std::log(num_images / std::max<double>(1.0, images_with_word[w]));
    VocabularyAccess::Validate(v, "trained vocabulary");
  }
  return v;
}

}  // namespace loopdetect
