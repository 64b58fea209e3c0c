#include "loopdetect/verification/matching.h"

#include <algorithm>
#include <climits>
#include <cstdint>

#include "loopdetect/descriptor.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {

void ValidateFeatures(const Features& features, const std::string& what) {
  if (features.keypoints.size() != features.descriptors.size())
    throw InvalidArgumentError(what + ": " + std::to_string(features.keypoints.size()) + " keypoints but " +
                               std::to_string(features.descriptors.size()) + " descriptors");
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
struct Nearest {
  int best = INT_MAX;
  int second = INT_MAX;
  int index = -1;  // feature of the other image at distance `best` (first one met on ties)

  void Offer(int distance, int other) {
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
template <typename QueryIt, typename MatchIt>
void CompareSets(const Features& query, QueryIt q_begin, QueryIt q_end, const Features& match, MatchIt m_begin,
                 MatchIt m_end, std::vector<Nearest>* query_nearest, std::vector<Nearest>* match_nearest) {
  for (QueryIt q = q_begin; q != q_end; ++q) {
    const Descriptor256& dq = query.descriptors[*q];
    Nearest& nq = (*query_nearest)[*q];
    for (MatchIt m = m_begin; m != m_end; ++m) {
      const int d = HammingDistance(dq, match.descriptors[*m]);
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

}  // namespace

std::vector<FeatureMatch> MatchFeatures(const GeometricVerificationOptions& options, const Features& query,
                                        const FeatureVector& query_fv, const Features& match,
                                        const FeatureVector& match_fv) {
  std::vector<FeatureMatch> matches;
  if (options.method == MatchingMethod::kNone || query.empty() || match.empty()) return matches;

  std::vector<Nearest> query_nearest(query.size());
  std::vector<Nearest> match_nearest_storage;
  std::vector<Nearest>* match_nearest = nullptr;
  if (options.mutual) {
    match_nearest_storage.resize(match.size());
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
        CompareSets(query, query_fv.begin_of(i), query_fv.end_of(i), match, match_fv.begin_of(j), match_fv.end_of(j),
                    &query_nearest, match_nearest);
        ++i;
        ++j;
      }
    }
  } else {
    CompareSets(query, Counter{0}, Counter{static_cast<std::uint32_t>(query.size())}, match, Counter{0},
                Counter{static_cast<std::uint32_t>(match.size())}, &query_nearest, match_nearest);
  }

  // Tests per query feature, then one query feature per match feature.
  constexpr int kUnclaimed = -1;
  std::vector<int> claimed_by(match.size(), kUnclaimed);
  for (std::size_t q = 0; q < query.size(); ++q) {
    const Nearest& n = query_nearest[q];
    if (n.index < 0 || n.best > options.max_hamming) continue;
    if (n.second != INT_MAX) {
      if (n.second == 0) continue;  // two exact duplicates: ambiguous
      if (static_cast<double>(n.best) > options.ratio * static_cast<double>(n.second)) continue;
    }
    if (options.mutual && match_nearest_storage[n.index].index != static_cast<int>(q)) continue;
    int& owner = claimed_by[n.index];
    // Query features are visited in ascending order, so on equal distances the lower index stays.
    if (owner == kUnclaimed || n.best < query_nearest[owner].best) owner = static_cast<int>(q);
  }
  for (std::size_t m = 0; m < match.size(); ++m) {
    if (claimed_by[m] == kUnclaimed) continue;
    matches.push_back({claimed_by[m], static_cast<int>(m), query_nearest[claimed_by[m]].best});
  }
  std::sort(matches.begin(), matches.end(),
            [](const FeatureMatch& a, const FeatureMatch& b) { return a.query_index < b.query_index; });
  return matches;
}

}  // namespace loopdetect::internal
