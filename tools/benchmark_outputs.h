// What `loopdetect benchmark` writes: benchmark.csv, benchmark.md and recall_at_k.csv, one row
// per (method, features, dataset) cell (the figures: tools/plots.h).
#pragma once

#include <string>
#include <vector>

#include "loopdetect/retrieval_metrics.h"

namespace loopdetect::cli {

struct BenchmarkRow {
  std::string method;
  std::string features;
  std::string dataset;
  // "ok"; "unsupported" (a features type not implemented); "error" (the dataset, its features,
  // its vocabulary or the method failed): `error` says why.
  std::string status = "ok";
  std::string error;
  int images = 0;
  BenchmarkScores scores;  // when ok
  ApDefinition map_definition = ApDefinition::kMeanPrecisionAtHits;
  double add_ms = 0.0;                // all adds (describe + add), ms
  double query_ms = 0.0;              // all queries (the index query alone), ms
  double extract_ms_per_image = 0.0;  // decode + features, mean per image (query regions included), ms
  std::string vocabulary;             // file, "trained ..." or "none"
  std::string index;                  // the index's description

  double map() const { return map_definition == ApDefinition::kOxfordTrapezoid ? scores.map_oxford : scores.map_mean_precision; }
};

// Header "method,features,dataset,images,queries,top1,recall_at_1,recall_at_5,recall_at_10,map,
// map_definition,map_oxford,map_mean_precision,ns_score,add_ms,query_ms,extract_ms_per_image,
// vocabulary,index,status,error"; scores empty in a row that is not ok.
std::string BenchmarkCsv(const std::vector<BenchmarkRow>& rows);
// One markdown table per dataset, then the rows that did not run with their reasons.
std::string BenchmarkMarkdown(const std::vector<BenchmarkRow>& rows);
// "method,features,dataset,k,recall" for every ok row, k = 1 .. max_k.
std::string RecallAtKCsv(const std::vector<BenchmarkRow>& rows);

}  // namespace loopdetect::cli
