// What `loopdetect retrieval` prints and writes: a summary, retrieval.json and ranking.csv.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "loopdetect/database.h"
#include "loopdetect/retrieval_metrics.h"

namespace loopdetect::cli {

struct RetrievalRun {
  std::string images_dir;
  std::string groups_file;
  std::vector<std::string> images;  // names as in the groups file; id = position
  std::vector<int> groups;
  // Per query: every other image, best first (database results, then the images sharing no
  // word with the query at score 0 in id order).
  std::vector<std::vector<QueryResult>> rankings;
  RetrievalScores scores;
  int self_first = 0;  // queries whose own image was the database's first result (N-S assumes all)
  std::string method;       // index.method
  std::string index;        // the index's description (method and parameters)
  std::string vocabulary;  // the file, or "trained on the images (k=.., L=..)"
  int branching = 0;
  int levels = 0;
  std::size_t words = 0;
  int num_features = 0;           // ORB features requested per image
  double mean_features = 0.0;     // features found per image, mean
  double features_ms = 0.0;       // median per image: decode + ORB
  double add_ms = 0.0;            // median per image: bag of words + database insertion
  double query_ms = 0.0;          // median per image: database query over all images
  double wall_s = 0.0;
};

void PrintRetrievalSummary(std::ostream& out, const RetrievalRun& run);
std::string RetrievalJson(const RetrievalRun& run);
// "query,rank,image,score", rank 1-based; at most `depth` rows per query (0 = all).
std::string RankingCsv(const RetrievalRun& run, int depth);

}  // namespace loopdetect::cli
