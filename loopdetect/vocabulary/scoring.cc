#include "loopdetect/scoring.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "loopdetect/errors.h"

namespace loopdetect {
namespace {

// Visits the words present in both vectors (merge of two sorted arrays).
template <typename F>
void ForCommonWords(const BowVector& a, const BowVector& b, F&& f) {
  auto ia = a.entries.begin(), ea = a.entries.end();
  auto ib = b.entries.begin(), eb = b.entries.end();
  while (ia != ea && ib != eb) {
    if (ia->word < ib->word) {
      ia = std::lower_bound(ia, ea, ib->word, [](const BowEntry& e, WordId w) { return e.word < w; });
    } else if (ib->word < ia->word) {
      ib = std::lower_bound(ib, eb, ia->word, [](const BowEntry& e, WordId w) { return e.word < w; });
    } else {
      f(ia->weight, ib->weight);
      ++ia;
      ++ib;
    }
  }
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// DBoW2's epsilon for words missing from the second vector in the KL divergence.
const double kLogEps = std::log(std::numeric_limits<double>::epsilon());

}  // namespace

double BowVector::WeightOf(WordId word) const {
  auto it = std::lower_bound(entries.begin(), entries.end(), word,
                             [](const BowEntry& e, WordId w) { return e.word < w; });
  return (it != entries.end() && it->word == word) ? it->weight : 0.0;
}

NormType RequiredNorm(ScoringType scoring) {
  switch (scoring) {
    case ScoringType::kL2:
    case ScoringType::kDotProduct:
      return NormType::kL2;
    default:
      return NormType::kL1;
  }
}

void Normalize(NormType norm, BowVector* v) {
  if (norm == NormType::kNone || v->empty()) return;
  double n = 0.0;
  if (norm == NormType::kL1) {
    for (const BowEntry& e : v->entries) n += std::fabs(e.weight);
  } else {
    for (const BowEntry& e : v->entries) n += e.weight * e.weight;
    n = std::sqrt(n);
  }
  if (n <= 0.0) return;
  for (BowEntry& e : v->entries) e.weight /= n;
}

double Score(ScoringType scoring, const BowVector& a, const BowVector& b) {
  double s = 0.0;
  switch (scoring) {
    case ScoringType::kL1:
      // |a-b| summed over all words = 2 - sum over common words of (|a|+|b|-|a-b|).
      ForCommonWords(a, b, [&](double x, double y) { s += std::fabs(x - y) - std::fabs(x) - std::fabs(y); });
      return -s / 2.0;
    case ScoringType::kL2:
      ForCommonWords(a, b, [&](double x, double y) { s += x * y; });
      return s >= 1.0 ? 1.0 : 1.0 - std::sqrt(1.0 - s);
    case ScoringType::kChiSquare:
      ForCommonWords(a, b, [&](double x, double y) {
        if (x + y != 0.0) s += x * y / (x + y);
      });
      return 2.0 * s;
    case ScoringType::kKL: {
      // D = sum_i a_i log(a_i / b_i), b_i = eps for words absent from b.
      std::size_t j = 0;
      for (const BowEntry& e : a.entries) {
        while (j < b.entries.size() && b.entries[j].word < e.word) ++j;
        if (e.weight <= 0.0) continue;
        if (j < b.entries.size() && b.entries[j].word == e.word && b.entries[j].weight > 0.0) {
          s += e.weight * std::log(e.weight / b.entries[j].weight);
        } else {
          s += e.weight * (std::log(e.weight) - kLogEps);
        }
      }
      return std::exp(-s);
    }
    case ScoringType::kBhattacharyya:
      ForCommonWords(a, b, [&](double x, double y) { s += std::sqrt(x * y); });
      return s;
    case ScoringType::kDotProduct:
      ForCommonWords(a, b, [&](double x, double y) { s += x * y; });
      return s;
  }
  return 0.0;
}

std::string ToString(WeightingType weighting) {
  switch (weighting) {
    case WeightingType::kTfIdf: return "tf-idf";
    case WeightingType::kTf: return "tf";
    case WeightingType::kIdf: return "idf";
    case WeightingType::kBinary: return "binary";
  }
  return "unknown";
}

std::string ToString(ScoringType scoring) {
  switch (scoring) {
    case ScoringType::kL1: return "l1";
    case ScoringType::kL2: return "l2";
    case ScoringType::kChiSquare: return "chi-square";
    case ScoringType::kKL: return "kl";
    case ScoringType::kBhattacharyya: return "bhattacharyya";
    case ScoringType::kDotProduct: return "dot-product";
  }
  return "unknown";
}

WeightingType ParseWeighting(const std::string& name) {
  const std::string n = Lower(name);
  for (WeightingType w : {WeightingType::kTfIdf, WeightingType::kTf, WeightingType::kIdf, WeightingType::kBinary}) {
    if (n == ToString(w)) return w;
  }
  if (n == "tfidf" || n == "tf_idf") return WeightingType::kTfIdf;
  throw InvalidArgumentError("unknown weighting '" + name + "' (expected tf-idf, tf, idf or binary)");
}

ScoringType ParseScoring(const std::string& name) {
  const std::string n = Lower(name);
  for (ScoringType s : {ScoringType::kL1, ScoringType::kL2, ScoringType::kChiSquare, ScoringType::kKL,
                        ScoringType::kBhattacharyya, ScoringType::kDotProduct}) {
    if (n == ToString(s)) return s;
  }
  throw InvalidArgumentError("unknown scoring '" + name +
                             "' (expected l1, l2, chi-square, kl, bhattacharyya or dot-product)");
}

}  // namespace loopdetect
