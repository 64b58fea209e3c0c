#include "loopdetect/retrieval_metrics.h"

#include <algorithm>
#include <map>
#include <string>

#include "loopdetect/errors.h"

namespace loopdetect {

double AveragePrecision(const std::vector<bool>& relevant, int num_relevant) {
  const int listed = static_cast<int>(std::count(relevant.begin(), relevant.end(), true));
  if (num_relevant < listed) {
    throw InvalidArgumentError("average precision: num_relevant " + std::to_string(num_relevant) + " is smaller than the " +
                               std::to_string(listed) + " relevant images in the ranking");
  }
  if (num_relevant == 0) return 0.0;
  double sum = 0.0;
  int found = 0;
  for (std::size_t r = 0; r < relevant.size(); ++r) {
    if (!relevant[r]) continue;
    ++found;
    sum += static_cast<double>(found) / static_cast<double>(r + 1);
  }
  return sum / static_cast<double>(num_relevant);
}

double OxfordAveragePrecision(const std::vector<bool>& relevant, int num_relevant) {
  const int listed = static_cast<int>(std::count(relevant.begin(), relevant.end(), true));
  if (num_relevant < listed) {
    throw InvalidArgumentError("average precision: num_relevant " + std::to_string(num_relevant) + " is smaller than the " +
                               std::to_string(listed) + " relevant images in the ranking");
  }
  if (num_relevant == 0) return 0.0;
  // compute_ap of the Oxford benchmark, step by step.
  double ap = 0.0, old_recall = 0.0, old_precision = 1.0;
  int hits = 0;
  for (std::size_t r = 0; r < relevant.size(); ++r) {
    hits += relevant[r];
    const double recall = static_cast<double>(hits) / num_relevant;
    const double precision = static_cast<double>(hits) / static_cast<double>(r + 1);
    ap += (recall - old_recall) * (old_precision + precision) / 2.0;
    old_recall = recall;
    old_precision = precision;
  }
  return ap;
}

const char* ApDefinitionName(ApDefinition definition) {
  return definition == ApDefinition::kOxfordTrapezoid ? "oxford_trapezoid" : "mean_precision_at_hits";
}

ApDefinition BenchmarkApDefinition(RetrievalDatasetType type) {
  return type == RetrievalDatasetType::kOxford || type == RetrievalDatasetType::kHolidays ? ApDefinition::kOxfordTrapezoid
                                                                                          : ApDefinition::kMeanPrecisionAtHits;
}

std::vector<bool> JudgeRanking(const std::vector<int>& ranking, const std::vector<int>& relevant, const std::vector<int>& junk) {
  std::vector<bool> judged;
  judged.reserve(ranking.size());
  for (int id : ranking) {
    if (std::binary_search(junk.begin(), junk.end(), id)) continue;
    judged.push_back(std::binary_search(relevant.begin(), relevant.end(), id));
  }
  return judged;
}

double BenchmarkScores::RecallAt(int k) const {
  if (recall_at.empty() || k < 1) return 0.0;
  return recall_at[std::min(recall_at.size(), static_cast<std::size_t>(k)) - 1];
}

BenchmarkScores ScoreBenchmark(const std::vector<std::vector<int>>& rankings, const std::vector<RetrievalQuery>& queries, int max_k) {
  if (rankings.size() != queries.size()) {
    throw InvalidArgumentError("benchmark scores: " + std::to_string(rankings.size()) + " rankings for " + std::to_string(queries.size()) +
                               " queries");
  }
  if (max_k < 1) throw InvalidArgumentError("benchmark scores: max_k must be >= 1 (got " + std::to_string(max_k) + ")");
  BenchmarkScores s;
  s.recall_at.assign(static_cast<std::size_t>(max_k), 0.0);
  std::vector<char> seen;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const RetrievalQuery& query = queries[q];
    seen.assign(static_cast<std::size_t>(std::max(query.database_size, 0)), 0);
    for (int id : rankings[q]) {
      if (id < 0 || id >= query.database_size || seen[static_cast<std::size_t>(id)]) {
        throw InvalidArgumentError("benchmark scores: ranking of query " + query.name + " holds image " + std::to_string(id) +
                                   (id < 0 || id >= query.database_size ? ", outside its database 0.." + std::to_string(query.database_size - 1)
                                                                        : ", listed twice"));
      }
      seen[static_cast<std::size_t>(id)] = 1;
    }
    if (query.relevant.empty()) {
      ++s.queries_without_relevant;
      continue;
    }
    ++s.queries;
    const std::vector<bool> judged = JudgeRanking(rankings[q], query.relevant, query.junk);
    const int num_relevant = static_cast<int>(query.relevant.size());
    const auto first_hit = std::find(judged.begin(), judged.end(), true);
    const std::size_t first = static_cast<std::size_t>(first_hit - judged.begin());  // judged.size() when none
    for (int k = 1; k <= max_k; ++k) s.recall_at[static_cast<std::size_t>(k - 1)] += first < static_cast<std::size_t>(k);
    s.map_mean_precision += AveragePrecision(judged, num_relevant);
    s.map_oxford += OxfordAveragePrecision(judged, num_relevant);
    s.ns_score += NsScore(judged, 4);
  }
  if (s.queries > 0) {
    const double n = static_cast<double>(s.queries);
    for (double& r : s.recall_at) r /= n;
    s.map_mean_precision /= n;
    s.map_oxford /= n;
    s.ns_score /= n;
  }
  s.top1_percent = 100.0 * s.recall_at[0];
  return s;
}

bool TopK(const std::vector<bool>& relevant, int k) {
  if (k < 1) throw InvalidArgumentError("top-k: k must be >= 1 (got " + std::to_string(k) + ")");
  const std::size_t n = std::min(relevant.size(), static_cast<std::size_t>(k));
  return std::find(relevant.begin(), relevant.begin() + static_cast<std::ptrdiff_t>(n), true) !=
         relevant.begin() + static_cast<std::ptrdiff_t>(n);
}

int NsScore(const std::vector<bool>& relevant, int top) {
  if (top < 1) throw InvalidArgumentError("N-S score: top must be >= 1 (got " + std::to_string(top) + ")");
  const std::size_t n = std::min(relevant.size(), static_cast<std::size_t>(top - 1));
  return 1 + static_cast<int>(std::count(relevant.begin(), relevant.begin() + static_cast<std::ptrdiff_t>(n), true));
}

RetrievalScores ScoreRankings(const std::vector<std::vector<int>>& rankings, const std::vector<int>& groups) {
  if (rankings.size() != groups.size()) {
    throw InvalidArgumentError("retrieval scores: " + std::to_string(rankings.size()) + " rankings for " +
                               std::to_string(groups.size()) + " images");
  }
  std::map<int, int> group_size;
  for (int g : groups) ++group_size[g];
  const int n = static_cast<int>(groups.size());
  RetrievalScores s;
  std::vector<char> seen(groups.size(), 0);
  for (int q = 0; q < n; ++q) {
    const std::vector<int>& ranking = rankings[static_cast<std::size_t>(q)];
    std::vector<bool> relevant;
    relevant.reserve(ranking.size());
    std::fill(seen.begin(), seen.end(), 0);
    for (int id : ranking) {
      if (id < 0 || id >= n || id == q || seen[static_cast<std::size_t>(id)]) {
        const std::string why = id < 0 || id >= n ? "outside 0.." + std::to_string(n - 1) : id == q ? "the query itself" : "listed twice";
        throw InvalidArgumentError("retrieval scores: ranking of query " + std::to_string(q) + " holds image " +
                                   std::to_string(id) + ", " + why);
      }
      seen[static_cast<std::size_t>(id)] = 1;
      relevant.push_back(groups[static_cast<std::size_t>(id)] == groups[static_cast<std::size_t>(q)]);
    }
    const int num_relevant = group_size[groups[static_cast<std::size_t>(q)]] - 1;
    if (num_relevant == 0) {
      ++s.queries_without_relevant;
      continue;
    }
    ++s.queries;
    s.top1_accuracy += TopK(relevant, 1);
    s.top5_accuracy += TopK(relevant, 5);
    s.mean_average_precision += AveragePrecision(relevant, num_relevant);
    s.ns_score += NsScore(relevant, 4);
  }
  if (s.queries > 0) {
    const double q = static_cast<double>(s.queries);
    s.top1_accuracy /= q;
    s.top5_accuracy /= q;
    s.mean_average_precision /= q;
    s.ns_score /= q;
  }
  return s;
}

}  // namespace loopdetect
