// Scores of ranked image retrieval (UKBench-style benchmarks: each object photographed several
// times; a query should bring back the other images of its group first).
//
// A ranking is, for one query, the other database images best first (the query itself is not
// in it). `relevant[r]` tells whether the image at rank r + 1 belongs to the query's group.
#pragma once

#include <vector>

#include "loopdetect/retrieval_datasets.h"

namespace loopdetect {

// Two definitions of average precision are used by the benchmarks; they differ on the same
// ranking ([bad, good, good] with 2 relevant: 7/12 by the first, 5/12 by Oxford's), so both are kept.
//
// AveragePrecision, "mean precision at the hits" (non-interpolated AP, TREC's):
// (1 / num_relevant) * sum over the ranks r (1-based) that hold a relevant
// image of precision@r = (relevant images among the first r) / r. Relevant images missing from
// the ranking contribute 0, so num_relevant is the number the ranking should contain (the
// group's other images). 1 when they come first, 0 when there is none to find (num_relevant 0).
// InvalidArgumentError when num_relevant is smaller than the relevant images listed.
double AveragePrecision(const std::vector<bool>& relevant, int num_relevant);

// Average precision as Oxford's compute_ap (Philbin et al., also Holidays' eval script) computes
// it: the area under the precision-recall curve by the trapezoid rule, the curve starting at
// (recall 0, precision 1) and stepping through every rank: at each rank r (1-based) the area
// grows by (recall_r - recall_{r-1}) * (precision_{r-1} + precision_r) / 2, so a relevant image
// at rank r adds (1 / num_relevant) * ((hits - 1) / (r - 1) + hits / r) / 2 (the first term 1
// at r = 1). Junk must already be removed from `relevant`. Same domain and errors as
// AveragePrecision.
double OxfordAveragePrecision(const std::vector<bool>& relevant, int num_relevant);

enum class ApDefinition {
  kMeanPrecisionAtHits,  // AveragePrecision
  kOxfordTrapezoid,      // OxfordAveragePrecision
};
const char* ApDefinitionName(ApDefinition definition);  // "mean_precision_at_hits", "oxford_trapezoid"
// The definition a benchmark's own evaluation uses: the trapezoid for oxford and holidays (their
// scripts), mean precision at the hits for the others (what `loopdetect retrieval` reports).
ApDefinition BenchmarkApDefinition(RetrievalDatasetType type);

// The ranking of one query judged against its ground truth, junk removed (Oxford's rule: a junk
// image is skipped, so it is neither relevant nor irrelevant and does not take a rank):
// element r tells whether the (r + 1)-th non-junk image of `ranking` is relevant. `relevant`
// and `junk` ascending.
std::vector<bool> JudgeRanking(const std::vector<int>& ranking, const std::vector<int>& relevant, const std::vector<int>& junk);

// Whether a relevant image is among the first k of the ranking (k >= 1, else
// InvalidArgumentError). The top-K accuracy of a benchmark is the mean of this over queries.
bool TopK(const std::vector<bool>& relevant, int k);

// UKBench's N-S (Nister-Stewenius) score of one query: the number of images of the query's group
// among the first `top` (4) results of a ranking that INCLUDES the query itself. The query is its
// own best match (every score is 1 for identical vectors), so it is taken as rank 1 and the
// ranking of the others fills ranks 2 .. top: 1 + relevant images among the first top - 1 of
// `relevant`. 4 is perfect for groups of 4. InvalidArgumentError when top < 1.
int NsScore(const std::vector<bool>& relevant, int top = 4);

struct RetrievalScores {
  int queries = 0;                   // queries scored: those whose group has another image
  int queries_without_relevant = 0;  // queries whose group has no other image (not scored)
  double top1_accuracy = 0.0;        // fraction of scored queries with TopK(.., 1)
  double top5_accuracy = 0.0;        // fraction with TopK(.., 5)
  double mean_average_precision = 0.0;  // mean AveragePrecision, num_relevant = group size - 1
  double ns_score = 0.0;             // mean NsScore(.., 4); 4.0 is perfect for groups of 4
};

// Scores every query q = 0 .. rankings.size()-1: rankings[q] lists other image ids best first,
// groups[i] is the group of image i (any integers). All 0 when no query is scored.
// InvalidArgumentError when rankings and groups differ in size, or a ranking holds its own query,
// an id outside 0 .. groups.size()-1 or an id twice.
RetrievalScores ScoreRankings(const std::vector<std::vector<int>>& rankings, const std::vector<int>& groups);

struct BenchmarkScores {
  int queries = 0;                   // queries scored: those with at least one relevant image
  int queries_without_relevant = 0;  // not scored (a group of one, a loop outside the database)
  // recall_at[k - 1], k = 1 .. max_k: fraction of scored queries with a relevant image among
  // the first k non-junk results (place recognition's recall@K; UKBench's top-K accuracy).
  std::vector<double> recall_at;
  // Percentage of correctly recognised places: 100 * recall_at[0] (the same number, in %).
  double top1_percent = 0.0;
  double map_mean_precision = 0.0;  // mean AveragePrecision over scored queries
  double map_oxford = 0.0;          // mean OxfordAveragePrecision over scored queries
  // Mean NsScore(.., 4) of the judged ranking: UKBench's N-S score, meaningful when the query
  // image is in its own junk set (groups, ukbench), 4.0 perfect for groups of 4.
  double ns_score = 0.0;
  double RecallAt(int k) const;  // recall_at[k - 1], or the last value for k > max_k; 0 when empty
};

// Scores rankings[q] (image ids best first) of queries[q]: junk skipped, relevant images the
// ranking misses contribute 0 to AP. InvalidArgumentError when the sizes differ, max_k < 1, or a
// ranking holds an id outside 0 .. database_size - 1 of its query or an id twice.
BenchmarkScores ScoreBenchmark(const std::vector<std::vector<int>>& rankings, const std::vector<RetrievalQuery>& queries, int max_k = 25);

}  // namespace loopdetect
