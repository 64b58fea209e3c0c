#include "tools/benchmark_outputs.h"

#include <algorithm>
#include <sstream>

#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

bool Ok(const BenchmarkRow& r) { return r.status == "ok"; }

}  // namespace

std::string BenchmarkCsv(const std::vector<BenchmarkRow>& rows) {
  std::ostringstream csv;
  csv << "method,features,dataset,images,queries,top1,recall_at_1,recall_at_5,recall_at_10,map,map_definition,map_oxford,"
         "map_mean_precision,ns_score,add_ms,query_ms,extract_ms_per_image,vocabulary,index,status,error\n";
  for (const BenchmarkRow& r : rows) {
    csv << CsvField(r.method) << ',' << CsvField(r.features) << ',' << CsvField(r.dataset) << ',';
    if (Ok(r)) {
      const BenchmarkScores& s = r.scores;
      csv << r.images << ',' << s.queries << ',' << FormatNumber("%.2f", s.top1_percent) << ',' << FormatNumber("%.4f", s.RecallAt(1))
          << ',' << FormatNumber("%.4f", s.RecallAt(5)) << ',' << FormatNumber("%.4f", s.RecallAt(10)) << ','
          << FormatNumber("%.4f", r.map()) << ',' << ApDefinitionName(r.map_definition) << ',' << FormatNumber("%.4f", s.map_oxford) << ','
          << FormatNumber("%.4f", s.map_mean_precision) << ',' << FormatNumber("%.3f", s.ns_score) << ','
          << FormatNumber("%.2f", r.add_ms) << ',' << FormatNumber("%.2f", r.query_ms) << ','
          << FormatNumber("%.2f", r.extract_ms_per_image) << ',';
    } else {
      csv << ",,,,,,,,,,,,,,";
    }
    csv << CsvField(r.vocabulary) << ',' << CsvField(r.index) << ',' << r.status << ',' << CsvField(r.error) << '\n';
  }
  return csv.str();
}

std::string BenchmarkMarkdown(const std::vector<BenchmarkRow>& rows) {
  std::ostringstream md;
  md << "# loopdetect benchmark\n\n"
     << "top-1 in %; recall@K = fraction of queries with a correct image among the first K (junk skipped); mAP by the "
        "dataset's own definition (oxford_trapezoid: Oxford's compute_ap, also Holidays'; mean_precision_at_hits otherwise); "
        "add / query = all adds / all queries, ms; extract = decode + features per image, ms.\n";
  std::vector<std::string> datasets;
  for (const BenchmarkRow& r : rows)
    if (std::find(datasets.begin(), datasets.end(), r.dataset) == datasets.end()) datasets.push_back(r.dataset);
  for (const std::string& d : datasets) {
    bool any = false;
    for (const BenchmarkRow& r : rows) any |= r.dataset == d && Ok(r);
    if (!any) continue;
    md << "\n## " << d << "\n\n| method | features | images | queries | top-1 % | R@1 | R@5 | R@10 | mAP | add ms | query ms | extract ms/image |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const BenchmarkRow& r : rows) {
      if (r.dataset != d || !Ok(r)) continue;
      const BenchmarkScores& s = r.scores;
      md << "| " << r.method << " | " << r.features << " | " << r.images << " | " << s.queries << " | " << FormatNumber("%.1f", s.top1_percent)
         << " | " << FormatNumber("%.3f", s.RecallAt(1)) << " | " << FormatNumber("%.3f", s.RecallAt(5)) << " | "
         << FormatNumber("%.3f", s.RecallAt(10)) << " | " << FormatNumber("%.3f", r.map()) << " (" << ApDefinitionName(r.map_definition)
         << ") | " << FormatNumber("%.1f", r.add_ms) << " | " << FormatNumber("%.1f", r.query_ms) << " | "
         << FormatNumber("%.1f", r.extract_ms_per_image) << " |\n";
    }
  }
  bool failed = false;
  for (const BenchmarkRow& r : rows) failed |= !Ok(r);
  if (failed) {
    md << "\n## Cells that did not run\n\n| method | features | dataset | status | reason |\n|---|---|---|---|---|\n";
    for (const BenchmarkRow& r : rows) {
      if (Ok(r)) continue;
      std::string reason = r.error;
      for (char& c : reason) c = c == '|' || c == '\n' ? ' ' : c;
      md << "| " << r.method << " | " << r.features << " | " << r.dataset << " | " << r.status << " | " << reason << " |\n";
    }
  }
  return md.str();
}

std::string RecallAtKCsv(const std::vector<BenchmarkRow>& rows) {
  std::ostringstream csv;
  csv << "method,features,dataset,k,recall\n";
  for (const BenchmarkRow& r : rows) {
    if (!Ok(r)) continue;
    for (std::size_t k = 0; k < r.scores.recall_at.size(); ++k) {
      csv << CsvField(r.method) << ',' << CsvField(r.features) << ',' << CsvField(r.dataset) << ',' << k + 1 << ','
          << FormatNumber("%.4f", r.scores.recall_at[k]) << '\n';
    }
  }
  return csv.str();
}

}  // namespace loopdetect::cli
