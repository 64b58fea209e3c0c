#include "loopdetect/verification/matching.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <limits>
#include <type_traits>
#include <cstdint>

#include "loopdetect/descriptor.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {

void ValidateFeatures(const Features& features, const std::string& what) {
  if (!features.orb()) {
    if (!features.descriptors.empty())
      throw InvalidArgumentError(what + ": " + DescribeKind(features.kind, features.width) + " features with ORB descriptors too");
    const std::size_t row = IsBinary(features.kind) ? static_cast<std::size_t>(features.row_bytes()) : static_cast<std::size_t>(features.width);
    const std::size_t stored = IsBinary(features.kind) ? features.binary.size() : features.floats.size();
    if (features.width <= 0 || stored % row != 0)
      throw InvalidArgumentError(what + ": " + std::to_string(stored) + " descriptor values are not whole rows of " +
                                 DescribeKind(features.kind, features.width));
  }
  if (features.keypoints.size() != features.size())
    throw InvalidArgumentError(what + ": " + std::to_string(features.keypoints.size()) + " keypoints but " +
                               std::to_string(features.size()) + " descriptors");
}

void ValidateFeatureVector(const FeatureVector& fv, std::size_t num_features, const std::string& what) {
  const std::string prefix = what + ": ";
  if (fv.nodes.empty()) {
    if (!fv.feature_indices.empty())
      throw InvalidArgumentError(prefix + "feature_indices given without any node");
    if (fv.offsets.size() > 1 || (fv.offsets.size() == 1 && fv.offsets[0] != 0))
      throw InvalidArgumentError(prefix + "offsets must be empty (or {0}) when there is no node");
    return;
  }
  if (fv.offsets.size() != fv.nodes.size() + 1)
    throw InvalidArgumentError(prefix + "offsets has " + std::to_string(fv.offsets.size()) + " entries, expected " +
                               std::to_string(fv.nodes.size() + 1) + " (nodes + 1)");
  if (fv.offsets.front() != 0) throw InvalidArgumentError(prefix + "offsets[0] must be 0");
  if (fv.offsets.back() != fv.feature_indices.size())
    throw InvalidArgumentError(prefix + "offsets.back() = " + std::to_string(fv.offsets.back()) +
                               " but feature_indices has " + std::to_string(fv.feature_indices.size()) + " entries");
  for (std::size_t i = 0; i < fv.nodes.size(); ++i) {
    if (fv.offsets[i] > fv.offsets[i + 1])
      throw InvalidArgumentError(prefix + "offsets decrease at node position " + std::to_string(i));
    if (i > 0 && fv.nodes[i - 1] >= fv.nodes[i])
      throw InvalidArgumentError(prefix + "nodes are not strictly ascending at position " + std::to_string(i));
  }
  std::vector<bool> seen(num_features, false);
  for (const std::uint32_t f : fv.feature_indices) {
    if (f >= num_features)
      throw InvalidArgumentError(prefix + "feature index " + std::to_string(f) + " out of range (the image has " +
                                 std::to_string(num_features) + " features)");
    if (seen[f]) throw InvalidArgumentError(prefix + "feature index " + std::to_string(f) + " listed more than once");
    seen[f] = true;
  }
}

namespace {

// Two nearest candidates of one feature among the other image's features.
template <typename Distance>
struct Nearest {
  Distance best = std::numeric_limits<Distance>::max();
  Distance second = std::numeric_limits<Distance>::max();
  int index = -1;  // feature of the other image at distance `best` (first one met on ties)

  void Offer(Distance distance, int other) {
    if (distance < best) {
      second = best;
      best = distance;
      index = other;
    } else if (distance < second) {
      second = distance;
    }
  }
};

// Compares query features [q_begin, q_end) with match features [m_begin, m_end).
template <typename Distance, typename DistanceFn, typename QueryIt, typename MatchIt>
void CompareSets(const DistanceFn& distance, QueryIt q_begin, QueryIt q_end, MatchIt m_begin, MatchIt m_end,
                 std::vector<Nearest<Distance>>* query_nearest, std::vector<Nearest<Distance>>* match_nearest) {
  for (QueryIt q = q_begin; q != q_end; ++q) {
    Nearest<Distance>& nq = (*query_nearest)[*q];
    for (MatchIt m = m_begin; m != m_end; ++m) {
      const Distance d = distance(*q, *m);
      nq.Offer(d, static_cast<int>(*m));
      if (match_nearest) (*match_nearest)[*m].Offer(d, static_cast<int>(*q));
    }
  }
}

// A simple counting iterator so that the exhaustive case reuses CompareSets.
struct Counter {
  std::uint32_t value;
  std::uint32_t operator*() const { return value; }
  Counter& operator++() {
    ++value;
    return *this;
  }
  friend bool operator!=(const Counter& a, const Counter& b) { return a.value != b.value; }
};

// The matching of MatchFeatures for one distance: Hamming bits (int) or L2 (float); `max_distance`
// bounds the best distance (the maximum of Distance: no bound).
template <typename Distance, typename DistanceFn>
std::vector<FeatureMatch> MatchWith(const GeometricVerificationOptions& options, const DistanceFn& distance, Distance max_distance,
                                    std::size_t query_size, const FeatureVector& query_fv, std::size_t match_size,
                                    const FeatureVector& match_fv) {
  std::vector<Nearest<Distance>> query_nearest(query_size);
  std::vector<Nearest<Distance>> match_nearest_storage;
  std::vector<Nearest<Distance>>* match_nearest = nullptr;
  if (options.mutual) {
    match_nearest_storage.resize(match_size);
    match_nearest = &match_nearest_storage;
  }

  if (options.method == MatchingMethod::kDirectIndex) {
    // Merge-walk the two ascending node lists; compare only features under a shared node.
    std::size_t i = 0, j = 0;
    while (i < query_fv.nodes.size() && j < match_fv.nodes.size()) {
      if (query_fv.nodes[i] < match_fv.nodes[j]) {
        ++i;
      } else if (match_fv.nodes[j] < query_fv.nodes[i]) {
        ++j;
      } else {
        CompareSets<Distance>(distance, query_fv.begin_of(i), query_fv.end_of(i), match_fv.begin_of(j), match_fv.end_of(j), &query_nearest,
                              match_nearest);
        ++i;
        ++j;
      }
    }
  } else {
    CompareSets<Distance>(distance, Counter{0}, Counter{static_cast<std::uint32_t>(query_size)}, Counter{0},
                          Counter{static_cast<std::uint32_t>(match_size)}, &query_nearest, match_nearest);
  }

  // Tests per query feature, then one query feature per match feature.
  constexpr int kUnclaimed = -1;
  constexpr Distance kNone = std::numeric_limits<Distance>::max();
  std::vector<int> claimed_by(match_size, kUnclaimed);
  for (std::size_t q = 0; q < query_size; ++q) {
    const Nearest<Distance>& n = query_nearest[q];
    if (n.index < 0 || n.best > max_distance) continue;
    if (n.second != kNone) {
      if (n.second == 0) continue;  // two exact duplicates: ambiguous
      if (static_cast<double>(n.best) > options.ratio * static_cast<double>(n.second)) continue;
    }
    if (options.mutual && match_nearest_storage[n.index].index != static_cast<int>(q)) continue;
    int& owner = claimed_by[n.index];
    // Query features are visited in ascending order, so on equal distances the lower index stays.
    if (owner == kUnclaimed || n.best < query_nearest[owner].best) owner = static_cast<int>(q);
  }
  std::vector<FeatureMatch> matches;
  for (std::size_t m = 0; m < match_size; ++m) {
    if (claimed_by[m] == kUnclaimed) continue;
    FeatureMatch match{claimed_by[m], static_cast<int>(m), 0};
    if constexpr (std::is_same_v<Distance, int>) {
      match.hamming = query_nearest[claimed_by[m]].best;
    } else {
      match.l2 = query_nearest[claimed_by[m]].best;
    }
    matches.push_back(match);
  }
  std::sort(matches.begin(), matches.end(),
            [](const FeatureMatch& a, const FeatureMatch& b) { return a.query_index < b.query_index; });
  return matches;
}

}  // namespace

int ScaledMaxHamming(int max_hamming, int width) {
  return static_cast<int>(std::lround(static_cast<double>(max_hamming) * width / Descriptor256::kBits));
}

std::vector<FeatureMatch> MatchFeatures(const GeometricVerificationOptions& options, const Features& query,
                                        const FeatureVector& query_fv, const Features& match,
                                        const FeatureVector& match_fv) {
  if (options.method == MatchingMethod::kNone || query.empty() || match.empty()) return {};
  if (query.kind != match.kind || query.width != match.width)
    throw InvalidArgumentError("cannot match " + DescribeKind(query.kind, query.width) + " descriptors with " +
                               DescribeKind(match.kind, match.width) + " descriptors");
  if (query.orb()) {
    const auto hamming = [&](std::uint32_t q, std::uint32_t m) { return HammingDistance(query.descriptors[q], match.descriptors[m]); };
    return MatchWith<int>(options, hamming, options.max_hamming, query.size(), query_fv, match.size(), match_fv);
  }
  if (IsBinary(query.kind)) {
    const int bytes = query.row_bytes();
    const auto hamming = [&](std::uint32_t q, std::uint32_t m) { return HammingDistance(query.binary_row(q), match.binary_row(m), bytes); };
    return MatchWith<int>(options, hamming, ScaledMaxHamming(options.max_hamming, query.width), query.size(), query_fv, match.size(), match_fv);
  }
  const int dim = query.width;
  const auto l2 = [&](std::uint32_t q, std::uint32_t m) { return std::sqrt(SquaredL2(query.float_row(q), match.float_row(m), dim)); };
  return MatchWith<float>(options, l2, std::numeric_limits<float>::max(), query.size(), query_fv, match.size(), match_fv);
}

}  // namespace loopdetect::internal
