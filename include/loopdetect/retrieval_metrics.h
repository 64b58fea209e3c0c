// Scores of ranked image retrieval (UKBench-style benchmarks: each object photographed several
// times; a query should bring back the other images of its group first).
//
// A ranking is, for one query, the other database images best first (the query itself is not
// in it). `relevant[r]` tells whether the image at rank r + 1 belongs to the query's group.
#pragma once

#include <vector>

namespace loopdetect {

// Average precision: (1 / num_relevant) * sum over the ranks r (1-based) that hold a relevant
// image of precision@r = (relevant images among the first r) / r. Relevant images missing from
// the ranking contribute 0, so num_relevant is the number the ranking should contain (the
// group's other images). 1 when they come first, 0 when there is none to find (num_relevant 0).
// InvalidArgumentError when num_relevant is smaller than the relevant images listed.
double AveragePrecision(const std::vector<bool>& relevant, int num_relevant);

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

}  // namespace loopdetect
