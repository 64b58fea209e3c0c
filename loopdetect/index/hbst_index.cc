#include "loopdetect/hbst_index.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/core/names.h"
#include "loopdetect/errors.h"
#include "loopdetect/index/hbst_tree.h"

namespace loopdetect {

void HbstOptions::Check() const {
  std::string errors;
  if (max_leaf_size < 1) errors += " max_leaf_size must be >= 1 descriptors (got " + std::to_string(max_leaf_size) + ");";
  if (max_distance < 0 || max_distance > Descriptor256::kBits)
    errors += " max_distance must be in 0..256 bits (got " + std::to_string(max_distance) + ");";
  if (max_depth < 0 || max_depth > Descriptor256::kBits)
    errors += " max_depth must be in 0..256 levels (got " + std::to_string(max_depth) + ");";
  if (!(split_balance_tolerance >= 0.0 && split_balance_tolerance <= 0.5))
    errors += " split_balance_tolerance must be in [0, 0.5] (got " + std::to_string(split_balance_tolerance) + ");";
  if (!errors.empty()) throw InvalidArgumentError("invalid HBST options:" + errors);
}

namespace {

constexpr std::uint32_t kBodyVersion = 1;

using internal::ExactDecimal;

// The leaf of each of the frame's descriptors. The groups of a described frame name a node on
// each descriptor's path (its leaf when it was described), so descents continue from there
// instead of from the root; groups that do not cover the descriptors (a frame not described by
// Describe) are ignored. Groups from another index give wrong leaves, never a bad access.
std::vector<std::uint32_t> LeavesOf(const internal::HbstTree& tree, const IndexedFrame& frame) {
  const std::size_t n = frame.descriptors.size();
  std::vector<std::uint32_t> leaves(n);
  const FeatureVector& g = frame.groups;
  bool usable = g.feature_indices.size() == n && g.offsets.size() == g.nodes.size() + 1 && (n == 0 || !g.nodes.empty());
  for (std::size_t k = 0; usable && k < g.nodes.size(); ++k) usable = g.nodes[k] < tree.num_nodes();
  for (std::size_t k = 0; usable && k + 1 < g.offsets.size(); ++k) usable = g.offsets[k] <= g.offsets[k + 1] && g.offsets[k + 1] <= n;
  for (std::size_t i = 0; usable && i < n; ++i) usable = g.feature_indices[i] < n;
  if (!usable) {
    tree.DescendAll(frame.descriptors.data(), n, leaves.data());
    return leaves;
  }
  for (std::size_t k = 0; k < g.nodes.size(); ++k)
    for (const std::uint32_t* p = g.begin_of(k); p != g.end_of(k); ++p) leaves[*p] = g.nodes[k];
  // Descriptors the groups miss start at the root (0).
  for (std::size_t i = 0; i < n; ++i)
    if (!tree.is_leaf(leaves[i])) leaves[i] = tree.Descend(frame.descriptors[i], leaves[i]);
  return leaves;
}

// (leaf, feature index) of every descriptor, sorted: the CSR groups, and the order Score merges on.
std::vector<std::uint64_t> LeafKeys(const std::vector<std::uint32_t>& leaves) {
  std::vector<std::uint64_t> keys(leaves.size());
  for (std::size_t i = 0; i < leaves.size(); ++i) keys[i] = (std::uint64_t{leaves[i]} << 32) | i;
  std::sort(keys.begin(), keys.end());
  return keys;
}

std::vector<std::uint32_t> DescendAll(const internal::HbstTree& tree, const Descriptor256* descriptors, std::size_t count) {
  std::vector<std::uint32_t> leaves(count);
  tree.DescendAll(descriptors, count, leaves.data());
  return leaves;
}

FeatureVector GroupsFromKeys(const std::vector<std::uint64_t>& keys) {
  FeatureVector fv;
  if (keys.empty()) return fv;
  fv.feature_indices.reserve(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const auto node = static_cast<NodeId>(keys[i] >> 32);
    if (fv.nodes.empty() || fv.nodes.back() != node) {
      fv.nodes.push_back(node);
      fv.offsets.push_back(static_cast<std::uint32_t>(i));
    }
    fv.feature_indices.push_back(static_cast<std::uint32_t>(keys[i] & 0xffffffffu));
  }
  fv.offsets.push_back(static_cast<std::uint32_t>(keys.size()));
  return fv;
}

class HbstIndex final : public PlaceIndex {
 public:
  explicit HbstIndex(const HbstOptions& options) : options_(options), tree_(options) { frame_offsets_.push_back(0); }

  IndexMethod method() const override { return IndexMethod::kHbst; }

  std::string Description() const override {
    return "hbst max_leaf_size=" + std::to_string(options_.max_leaf_size) + " max_distance=" + std::to_string(options_.max_distance) +
           " max_depth=" + std::to_string(options_.max_depth) +
           " split_balance_tolerance=" + ExactDecimal(options_.split_balance_tolerance);
  }

  IndexedFrame Describe(const std::vector<Descriptor256>& descriptors) const override {
    IndexedFrame frame;
    frame.groups = GroupsFromKeys(LeafKeys(DescendAll(tree_, descriptors.data(), descriptors.size())));
    frame.descriptors = descriptors;
    return frame;
  }

  std::vector<QueryResult> Query(const IndexedFrame& query, int max_results, std::int64_t max_frame) const override {
    std::vector<QueryResult> results;
    const std::size_t n = query.descriptors.size();
    if (max_frame < 0 || max_results <= 0 || size() == 0 || n == 0) return results;
    const auto last = static_cast<FrameId>(std::min<std::int64_t>(max_frame, static_cast<std::int64_t>(size()) - 1));
    votes_.resize(size(), 0);
    last_voter_.resize(size(), 0);
    touched_.clear();
    const std::vector<std::uint32_t> leaves = LeavesOf(tree_, query);
    for (std::size_t i = 0; i < n; ++i) {
      const Descriptor256& d = query.descriptors[i];
      const internal::HbstTree::LeafView leaf = tree_.leaf(leaves[i]);
      const auto voter = static_cast<std::uint32_t>(i + 1);  // 0 = "no voter yet"
      for (std::size_t j = 0; j < leaf.size; ++j) {
        const FrameId f = leaf.entries[j].frame;
        if (f > last || last_voter_[f] == voter) continue;
        if (HammingDistance(d, leaf.entries[j].descriptor) > options_.max_distance) continue;
        last_voter_[f] = voter;  // each query descriptor votes at most once per frame
        if (votes_[f]++ == 0) touched_.push_back(f);
      }
    }
    // Votes are the score's numerator (same denominator for all frames): rank on integers.
    auto better = [this](FrameId a, FrameId b) { return votes_[a] > votes_[b] || (votes_[a] == votes_[b] && a < b); };
    const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(max_results), touched_.size());
    std::partial_sort(touched_.begin(), touched_.begin() + static_cast<std::ptrdiff_t>(k), touched_.end(), better);
    results.reserve(k);
    for (std::size_t r = 0; r < k; ++r)
      results.push_back({touched_[r], static_cast<double>(votes_[touched_[r]]) / static_cast<double>(n)});
    for (const FrameId f : touched_) {
      votes_[f] = 0;
      last_voter_[f] = 0;
    }
    return results;
  }

  double Score(const IndexedFrame& a, const IndexedFrame& b) const override {
    return ScoreDescriptors(a.descriptors.data(), LeavesOf(tree_, a), b.descriptors.data(), LeavesOf(tree_, b));
  }

  double ScoreAdded(const IndexedFrame& query, FrameId frame) const override {
    CheckFrame(frame, "ScoreAdded");
    return ScoreDescriptors(query.descriptors.data(), LeavesOf(tree_, query), FrameBegin(frame),
                            DescendAll(tree_, FrameBegin(frame), FrameSize(frame)));
  }

  FrameId Add(const IndexedFrame& frame) override {
    if (size() >= std::numeric_limits<FrameId>::max()) throw InvalidArgumentError("HBST index is full");
    if (frame.descriptors.size() > std::numeric_limits<std::uint32_t>::max())
      throw InvalidArgumentError("HBST index: a frame has more than 2^32 - 1 descriptors");
    const auto id = static_cast<FrameId>(size());
    descriptors_.insert(descriptors_.end(), frame.descriptors.begin(), frame.descriptors.end());
    frame_offsets_.push_back(descriptors_.size());
    // Descends from the root rather than from frame.groups: groups from before a Deserialize or
    // from another index would misplace descriptors for good, not just for one query.
    tree_.AddFrame(id, frame.descriptors.data(), frame.descriptors.size());
    return id;
  }

  FeatureVector Groups(FrameId frame) const override {
    CheckFrame(frame, "Groups");
    return GroupsFromKeys(LeafKeys(DescendAll(tree_, FrameBegin(frame), FrameSize(frame))));
  }

  std::size_t size() const override { return frame_offsets_.size() - 1; }
  std::size_t num_entries() const override { return descriptors_.size(); }
  bool GroupsChangeWithAdds() const override { return true; }

  std::size_t MemoryBytes() const override {
    return tree_.MemoryBytes() + descriptors_.capacity() * sizeof(Descriptor256) + frame_offsets_.capacity() * sizeof(std::uint64_t) +
           (votes_.capacity() + last_voter_.capacity() + touched_.capacity()) * sizeof(std::uint32_t);
  }

  // Body: description, version, frame offsets, all descriptors. The tree is a deterministic
  // function of the frames added, so loading replays the adds instead of storing nodes.
  void Serialize(internal::BinaryWriter* out) const override {
    out->PutString(Description());
    out->Put<std::uint32_t>(kBodyVersion);
    out->PutVector(frame_offsets_);
    out->PutVector(descriptors_);
  }

  void Deserialize(internal::BinaryReader* in) override {
    const std::string description = in->GetString();
    if (description != Description())
      in->Fail("HBST index saved as '" + description + "' cannot be loaded into an index configured as '" + Description() + "'");
    const auto version = in->Get<std::uint32_t>();
    if (version != kBodyVersion)
      in->Fail("HBST index body version " + std::to_string(version) + " (expected " + std::to_string(kBodyVersion) + ")");
    std::vector<std::uint64_t> offsets = in->GetVector<std::uint64_t>();
    std::vector<Descriptor256> descriptors = in->GetVector<Descriptor256>();
    if (offsets.empty() || offsets.front() != 0) in->Fail("HBST frame offsets do not start at 0");
    if (offsets.size() - 1 > std::numeric_limits<FrameId>::max()) in->Fail("HBST index has too many frames");
    for (std::size_t f = 1; f < offsets.size(); ++f) {
      if (offsets[f] < offsets[f - 1]) in->Fail("HBST frame offsets decrease at frame " + std::to_string(f - 1));
      if (offsets[f] - offsets[f - 1] > std::numeric_limits<std::uint32_t>::max())
        in->Fail("HBST frame " + std::to_string(f - 1) + " has more than 2^32 - 1 descriptors");
    }
    if (offsets.back() != descriptors.size())
      in->Fail("HBST frame offsets end at " + std::to_string(offsets.back()) + " but " + std::to_string(descriptors.size()) +
               " descriptors are stored");
    internal::HbstTree tree(options_);
    for (std::size_t f = 0; f + 1 < offsets.size(); ++f)
      tree.AddFrame(static_cast<FrameId>(f), descriptors.data() + offsets[f], offsets[f + 1] - offsets[f]);
    tree_ = std::move(tree);
    frame_offsets_ = std::move(offsets);
    descriptors_ = std::move(descriptors);
    votes_.clear();
    last_voter_.clear();
    touched_.clear();
  }

 private:
  void CheckFrame(FrameId frame, const char* what) const {
    if (frame >= size())
      throw InvalidArgumentError(std::string("HBST ") + what + ": frame " + std::to_string(frame) + " is not in the index (" +
                                 std::to_string(size()) + " frames)");
  }
  const Descriptor256* FrameBegin(FrameId frame) const { return descriptors_.data() + frame_offsets_[frame]; }
  std::size_t FrameSize(FrameId frame) const { return frame_offsets_[frame + 1] - frame_offsets_[frame]; }

  // Fraction of a's descriptors with a descriptor of b within max_distance in the same leaf of
  // the current tree: Query's score of a against b had b been added with the tree unchanged.
  double ScoreDescriptors(const Descriptor256* a, const std::vector<std::uint32_t>& leaves_a, const Descriptor256* b,
                          const std::vector<std::uint32_t>& leaves_b) const {
    const std::size_t na = leaves_a.size();
    if (na == 0) return 0.0;
    const std::vector<std::uint64_t> ka = LeafKeys(leaves_a);
    const std::vector<std::uint64_t> kb = LeafKeys(leaves_b);
    std::size_t matched = 0;
    std::size_t jb = 0;
    for (std::size_t ia = 0; ia < ka.size();) {
      const std::uint64_t leaf = ka[ia] >> 32;
      std::size_t ea = ia;
      while (ea < ka.size() && (ka[ea] >> 32) == leaf) ++ea;
      while (jb < kb.size() && (kb[jb] >> 32) < leaf) ++jb;
      std::size_t eb = jb;
      while (eb < kb.size() && (kb[eb] >> 32) == leaf) ++eb;
      for (std::size_t i = ia; i < ea; ++i) {
        const Descriptor256& d = a[ka[i] & 0xffffffffu];
        for (std::size_t j = jb; j < eb; ++j) {
          if (HammingDistance(d, b[kb[j] & 0xffffffffu]) <= options_.max_distance) {
            ++matched;
            break;
          }
        }
      }
      ia = ea;
      jb = eb;
    }
    return static_cast<double>(matched) / static_cast<double>(na);
  }

  HbstOptions options_;
  internal::HbstTree tree_;
  std::vector<Descriptor256> descriptors_;       // every added frame's descriptors, frame after frame
  std::vector<std::uint64_t> frame_offsets_;     // frame f: descriptors_[offsets[f] .. offsets[f+1])
  // Query scratch, all zero between queries: votes per frame, and the last query descriptor
  // (1-based) that voted for it.
  mutable std::vector<std::uint32_t> votes_;
  mutable std::vector<std::uint32_t> last_voter_;
  mutable std::vector<FrameId> touched_;
};

}  // namespace

std::unique_ptr<PlaceIndex> MakeHbstIndex(const HbstOptions& options) {
  options.Check();
  return std::make_unique<HbstIndex>(options);
}

}  // namespace loopdetect
