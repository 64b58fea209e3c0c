// Scoring through an inverted index, shared by the vocabulary tree's Database and HashBoW: the
// per-posting term of each scoring (summed over the words query and frame share), the score from
// that sum, and the best-k selection of the frames (internal).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/database.h"
#include "loopdetect/scoring.h"

namespace loopdetect::internal {

// Term of one shared word, query weight q and frame weight d (see scoring.cc).
template <ScoringType S>
inline double PostingTerm(double q, double d, double log_eps) {
  if constexpr (S == ScoringType::kL1) return std::min(q, d);  // |q-d| - q - d = -2 min(q, d) for q, d > 0
  if constexpr (S == ScoringType::kL2 || S == ScoringType::kDotProduct) return q * d;
  if constexpr (S == ScoringType::kChiSquare) return q * d / (q + d);
  if constexpr (S == ScoringType::kKL) return q * (log_eps - std::log(d));
  if constexpr (S == ScoringType::kBhattacharyya) return std::sqrt(q * d);
  return 0.0;
}

// Calls f(std::integral_constant<ScoringType, s>{}) for the runtime `s` (the accumulation loops
// are instantiated per scoring).
template <typename F>
inline void WithScoring(ScoringType s, F&& f) {
  switch (s) {
    case ScoringType::kL1: f(std::integral_constant<ScoringType, ScoringType::kL1>{}); break;
    case ScoringType::kL2: f(std::integral_constant<ScoringType, ScoringType::kL2>{}); break;
    case ScoringType::kChiSquare: f(std::integral_constant<ScoringType, ScoringType::kChiSquare>{}); break;
    case ScoringType::kKL: f(std::integral_constant<ScoringType, ScoringType::kKL>{}); break;
    case ScoringType::kBhattacharyya: f(std::integral_constant<ScoringType, ScoringType::kBhattacharyya>{}); break;
    case ScoringType::kDotProduct: f(std::integral_constant<ScoringType, ScoringType::kDotProduct>{}); break;
  }
}

// KL: the sum over all query words, corrected per shared word by the terms (0 for the others).
inline double KlConstant(ScoringType s, const BowVector& query, double log_eps) {
  double c = 0.0;
  if (s == ScoringType::kKL)
    for (const BowEntry& e : query.entries)
      if (e.weight > 0) c += e.weight * (std::log(e.weight) - log_eps);
  return c;
}

// The score of a frame from the sum of its terms.
inline double ScoreOfSum(ScoringType s, double sum, double kl_constant) {
  switch (s) {
    case ScoringType::kL1: return sum;
    case ScoringType::kL2: return sum >= 1.0 ? 1.0 : 1.0 - std::sqrt(1.0 - sum);
    case ScoringType::kChiSquare: return 2.0 * sum;
    case ScoringType::kKL: return std::exp(-(kl_constant + sum));
    case ScoringType::kBhattacharyya:
    case ScoringType::kDotProduct: return sum;
  }
  return 0.0;
}

// The best `k` results offered, best score first, ties: lower frame id first. A min-heap while
// scanning, instead of sorting every frame.
class BestResults {
 public:
  BestResults(std::size_t k, std::size_t capacity) : k_(k) { results_.reserve(std::min(k, capacity)); }
  void Offer(const QueryResult& r) {
    if (results_.size() < k_) {
      results_.push_back(r);
      std::push_heap(results_.begin(), results_.end(), Better);  // worst kept result on top
    } else if (Better(r, results_.front())) {
      std::pop_heap(results_.begin(), results_.end(), Better);
      results_.back() = r;
      std::push_heap(results_.begin(), results_.end(), Better);
    }
  }
  std::vector<QueryResult> Take() {
    std::sort(results_.begin(), results_.end(), Better);
    return std::move(results_);
  }

 private:
  static bool Better(const QueryResult& a, const QueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.frame < b.frame);
  }
  std::size_t k_;
  std::vector<QueryResult> results_;
};

}  // namespace loopdetect::internal
