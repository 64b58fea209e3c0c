// The vocabulary tree database's query as it was before the flat-array rewrite (commit bf60e21),
// kept as the reference that the fast one must equal: the same ranked frames, the same scores bit
// for bit. A vector of postings per word, a dense double accumulator scanned over every frame,
// a heap for the best k. Header-only, used by `loopdetect bench detector` / `bench soak` (the
// baseline measured in the same run) and by test/database_query_test.cc. Not for production.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/database.h"
#include "loopdetect/scoring.h"

namespace loopdetect::cli {

class ReferenceQueryIndex {
 public:
  ReferenceQueryIndex(std::size_t num_words, ScoringType scoring) : scoring_(scoring), postings_(num_words) {}

  void Add(const BowVector& bow) {
    const auto frame = static_cast<FrameId>(frames_++);
    for (const BowEntry& e : bow.entries)
      if (e.word < postings_.size()) postings_[e.word].push_back({frame, static_cast<float>(e.weight)});
    accumulated_.push_back(0.0);
  }
  std::size_t size() const { return frames_; }

  std::vector<QueryResult> Query(const BowVector& bow, int max_results, std::int64_t max_frame) const {
    if (max_frame < 0 || max_results <= 0 || frames_ == 0) return {};
    const auto last = static_cast<FrameId>(std::min<std::int64_t>(max_frame, static_cast<std::int64_t>(frames_) - 1));
    const double log_eps = std::log(std::numeric_limits<double>::epsilon());
    switch (scoring_) {
      case ScoringType::kL1: Accumulate<ScoringType::kL1>(bow, last, log_eps); break;
      case ScoringType::kL2: Accumulate<ScoringType::kL2>(bow, last, log_eps); break;
      case ScoringType::kChiSquare: Accumulate<ScoringType::kChiSquare>(bow, last, log_eps); break;
      case ScoringType::kKL: Accumulate<ScoringType::kKL>(bow, last, log_eps); break;
      case ScoringType::kBhattacharyya: Accumulate<ScoringType::kBhattacharyya>(bow, last, log_eps); break;
      case ScoringType::kDotProduct: Accumulate<ScoringType::kDotProduct>(bow, last, log_eps); break;
    }
    double kl_constant = 0.0;
    if (scoring_ == ScoringType::kKL)
      for (const BowEntry& e : bow.entries)
        if (e.weight > 0) kl_constant += e.weight * (std::log(e.weight) - log_eps);
    std::vector<QueryResult> best;
    const auto k = static_cast<std::size_t>(max_results);
    best.reserve(std::min<std::size_t>(k, static_cast<std::size_t>(last) + 1));
    for (FrameId f = 0; f <= last; ++f) {
      const double acc = accumulated_[f];
      if (acc == 0.0) continue;
      accumulated_[f] = 0.0;
      const QueryResult r{f, ScoreOfSum(acc, kl_constant)};
      if (best.size() < k) {
        best.push_back(r);
        std::push_heap(best.begin(), best.end(), Better);
      } else if (Better(r, best.front())) {
        std::pop_heap(best.begin(), best.end(), Better);
        best.back() = r;
        std::push_heap(best.begin(), best.end(), Better);
      }
    }
    std::sort(best.begin(), best.end(), Better);
    return best;
  }

 private:
  struct Posting {
    FrameId frame;
    float weight;
  };
  static bool Better(const QueryResult& a, const QueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.frame < b.frame);
  }
  template <ScoringType S>
  static double Term(double q, double d, double log_eps) {
    if constexpr (S == ScoringType::kL1) return std::min(q, d);
    if constexpr (S == ScoringType::kL2 || S == ScoringType::kDotProduct) return q * d;
    if constexpr (S == ScoringType::kChiSquare) return q * d / (q + d);
    if constexpr (S == ScoringType::kKL) return q * (log_eps - std::log(d));
    if constexpr (S == ScoringType::kBhattacharyya) return std::sqrt(q * d);
    return 0.0;
  }
  double ScoreOfSum(double sum, double kl_constant) const {
    switch (scoring_) {
      case ScoringType::kL1: return sum;
      case ScoringType::kL2: return sum >= 1.0 ? 1.0 : 1.0 - std::sqrt(1.0 - sum);
      case ScoringType::kChiSquare: return 2.0 * sum;
      case ScoringType::kKL: return std::exp(-(kl_constant + sum));
      case ScoringType::kBhattacharyya:
      case ScoringType::kDotProduct: return sum;
    }
    return 0.0;
  }
  template <ScoringType S>
  void Accumulate(const BowVector& bow, FrameId last, double log_eps) const {
    double* acc = accumulated_.data();
    for (const BowEntry& e : bow.entries) {
      if (e.word >= postings_.size()) continue;
      const double q = e.weight;
      if (q <= 0.0) continue;
      for (const Posting& p : postings_[e.word]) {
        if (p.frame > last) break;
        acc[p.frame] += Term<S>(q, p.weight, log_eps);
      }
    }
  }

  ScoringType scoring_;
  std::size_t frames_ = 0;
  std::vector<std::vector<Posting>> postings_;
  mutable std::vector<double> accumulated_;
};

}  // namespace loopdetect::cli
