#include "tools/retrieval_outputs.h"

#include <ostream>
#include <sstream>

#include "tools/json_text.h"
#include "tools/text_format.h"

namespace loopdetect::cli {

void PrintRetrievalSummary(std::ostream& out, const RetrievalRun& run) {
  const RetrievalScores& s = run.scores;
  out << "images: " << run.images.size() << " (" << run.images_dir << ")\n"
      << "ground truth: " << run.groups_file << "\n"
      << "method: " << run.method << " (" << run.index << ")\n"
      << "vocabulary: " << run.vocabulary << ", " << run.words << " words\n"
      << "features: " << run.num_features << " ORB requested, " << FormatNumber("%.1f", run.mean_features) << " found per image\n"
      << "queries: " << s.queries << " scored";
  if (s.queries_without_relevant > 0) out << ", " << s.queries_without_relevant << " without another image of their group";
  out << "\n"
      << "top1_accuracy: " << FormatNumber("%.4f", s.top1_accuracy) << "\n"
      << "top5_accuracy: " << FormatNumber("%.4f", s.top5_accuracy) << "\n"
      << "mAP: " << FormatNumber("%.4f", s.mean_average_precision) << "\n"
      << "ns_score: " << FormatNumber("%.3f", s.ns_score) << " (of 4; the query counts as its own first result: it was for "
      << run.self_first << " of " << run.images.size() << " queries)\n"
      << "median ms per image: features " << FormatNumber("%.2f", run.features_ms) << ", add " << FormatNumber("%.3f", run.add_ms)
      << ", query " << FormatNumber("%.3f", run.query_ms) << "\n"
      << "wall_seconds: " << FormatNumber("%.1f", run.wall_s) << "\n";
}

std::string RetrievalJson(const RetrievalRun& run) {
  const RetrievalScores& s = run.scores;
  std::ostringstream j;
  j << "{\n"
    << "  \"images_dir\": " << JsonQuote(run.images_dir) << ",\n"
    << "  \"groups_file\": " << JsonQuote(run.groups_file) << ",\n"
    << "  \"images\": " << run.images.size() << ",\n"
    << "  \"queries\": " << s.queries << ",\n"
    << "  \"queries_without_relevant\": " << s.queries_without_relevant << ",\n"
    << "  \"top1_accuracy\": " << JsonNumber(s.top1_accuracy) << ",\n"
    << "  \"top5_accuracy\": " << JsonNumber(s.top5_accuracy) << ",\n"
    << "  \"map\": " << JsonNumber(s.mean_average_precision) << ",\n"
    << "  \"ns_score\": " << JsonNumber(s.ns_score) << ",\n"
    << "  \"self_first\": " << run.self_first << ",\n"
    << "  \"method\": " << JsonQuote(run.method) << ",\n"
    << "  \"index\": " << JsonQuote(run.index) << ",\n"
    << "  \"vocabulary\": " << JsonQuote(run.vocabulary) << ",\n"
    << "  \"k\": " << run.branching << ",\n"
    << "  \"levels\": " << run.levels << ",\n"
    << "  \"words\": " << run.words << ",\n"
    << "  \"features_requested\": " << run.num_features << ",\n"
    << "  \"features_mean\": " << JsonNumber(run.mean_features, 1) << ",\n"
    << "  \"features_median_ms\": " << JsonNumber(run.features_ms, 3) << ",\n"
    << "  \"add_median_ms\": " << JsonNumber(run.add_ms, 4) << ",\n"
    << "  \"query_median_ms\": " << JsonNumber(run.query_ms, 4) << ",\n"
    << "  \"wall_seconds\": " << JsonNumber(run.wall_s, 2) << "\n}\n";
  return j.str();
}

std::string RankingCsv(const RetrievalRun& run, int depth) {
  std::ostringstream csv;
  csv << "query,rank,image,score\n";
  for (std::size_t q = 0; q < run.rankings.size(); ++q) {
    const std::vector<QueryResult>& ranking = run.rankings[q];
    const std::size_t n = depth > 0 ? std::min(ranking.size(), static_cast<std::size_t>(depth)) : ranking.size();
    for (std::size_t r = 0; r < n; ++r) {
      csv << CsvField(run.images[q]) << ',' << r + 1 << ',' << CsvField(run.images[ranking[r].frame]) << ','
          << FormatNumber("%.6f", ranking[r].score) << '\n';
    }
  }
  return csv.str();
}

}  // namespace loopdetect::cli
