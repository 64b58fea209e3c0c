#include "tools/gt_compare_output.h"

#include <algorithm>
#include <cstdio>
#include <ostream>
#include <sstream>

#include "tools/json_text.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

std::string Percent(std::int64_t part, std::int64_t whole) {
  return whole == 0 ? "-" : FormatNumber("%.1f%%", 100.0 * static_cast<double>(part) / static_cast<double>(whole));
}

std::string Rule(const GroundTruthOptions& r) {
  return "radius " + FormatNumber("%g", r.radius_m) + " m, min gap " + FormatNumber("%g", r.min_gap_s) + " s, min travel " +
         FormatNumber("%g", r.min_travel_m) + " m";
}

}  // namespace

void PrintGroundTruthComparison(std::ostream& out, const GtCompareSources& sources, const GroundTruthComparison& c) {
  const DistanceSummary& d = c.published_distances;
  out << "positions: " << sources.positions << "\n"
      << "times: " << (sources.times.empty() ? "synthetic (fixed interval)" : sources.times) << "\n"
      << "published pairs: " << sources.pairs << "\n"
      << "rule: " << Rule(c.rule) << "\n"
      << "frames: " << c.frames << " (" << c.positioned_frames << " with a position)\n"
      << "pose-derived: " << c.pose_pairs << " true-loop pairs, " << c.pose_loop_frames << " loop frames\n"
      << "published: " << c.published_pairs << " pairs, " << c.published_query_frames << " query frames, "
      << c.published_frames << " frames in either role\n"
      << "published pairs under our rule:\n"
      << "  true loops:             " << c.published_true_loops << " (" << Percent(c.published_true_loops, c.published_pairs) << ")\n"
      << "  eligible, farther:      " << c.published_eligible_far << " (" << Percent(c.published_eligible_far, c.published_pairs) << ")\n"
      << "  not eligible:           " << c.published_not_eligible() << " (" << Percent(c.published_not_eligible(), c.published_pairs)
      << "): too close in time " << c.published_too_close_in_time << ", too little travel " << c.published_too_little_travel
      << ", no position " << c.published_without_position << "\n"
      << "  smallest gap / travel:  " << FormatNumber("%.2f", c.published_min_gap_s) << " s / "
      << FormatNumber("%.2f", c.published_min_travel_m) << " m\n"
      << "loop frames: " << c.common_frames << " in both; ours also published as a query: "
      << Percent(c.common_frames, c.pose_loop_frames) << " (" << c.pose_loop_frames_not_published
      << " missing); published queries that are ours: " << Percent(c.common_frames, c.published_query_frames) << " ("
      << c.published_query_frames_not_pose_loops << " not)\n"
      << "published pair distances (m, " << d.count << " pairs with positions): min " << FormatNumber("%.2f", d.min_m)
      << ", median " << FormatNumber("%.2f", d.median_m) << ", p90 " << FormatNumber("%.2f", d.p90_m) << ", p95 "
      << FormatNumber("%.2f", d.p95_m) << ", max " << FormatNumber("%.2f", d.max_m) << "\n";
  const std::int64_t largest = std::max<std::int64_t>(
      d.beyond, d.histogram.empty() ? 0 : *std::max_element(d.histogram.begin(), d.histogram.end()));
  auto bar = [&](std::int64_t n) { return std::string(largest == 0 ? 0 : static_cast<std::size_t>(40 * n / largest), '#'); };
  for (std::size_t k = 0; k < d.histogram.size(); ++k) {
    char label[48];
    std::snprintf(label, sizeof(label), "  [%5.1f, %5.1f) ", static_cast<double>(k) * d.bin_m, static_cast<double>(k + 1) * d.bin_m);
    char count[24];
    std::snprintf(count, sizeof(count), "%7lld ", static_cast<long long>(d.histogram[k]));
    out << label << count << bar(d.histogram[k]) << "\n";
  }
  char beyond[64];
  std::snprintf(beyond, sizeof(beyond), "  >= %-9.1f    %7lld ", static_cast<double>(d.histogram.size()) * d.bin_m,
                static_cast<long long>(d.beyond));
  out << beyond << bar(d.beyond) << "\n";
  if (c.sweep.empty()) return;
  const RadiusAgreement& bp = c.sweep[static_cast<std::size_t>(c.best_pair_f1)];
  const RadiusAgreement& bf = c.sweep[static_cast<std::size_t>(c.best_frame_f1)];
  out << "radius sweep (same gap and travel): best pair F1 " << FormatNumber("%.3f", bp.pair_f1) << " at "
      << FormatNumber("%g", bp.radius_m) << " m, best frame F1 " << FormatNumber("%.3f", bf.frame_f1) << " at "
      << FormatNumber("%g", bf.radius_m) << " m\n"
      << "  radius_m  pose_pairs  common_pairs  pair_f1  loop_frames  common_frames  frame_f1\n";
  for (const RadiusAgreement& a : c.sweep) {
    char row[160];
    std::snprintf(row, sizeof(row), "  %8g  %10lld  %12lld  %7.3f  %11d  %13d  %8.3f\n", a.radius_m,
                  static_cast<long long>(a.pose_pairs), static_cast<long long>(a.common_pairs), a.pair_f1, a.pose_loop_frames,
                  a.common_frames, a.frame_f1);
    out << row;
  }
}

std::string GroundTruthComparisonJson(const GtCompareSources& sources, const GroundTruthComparison& c) {
  const DistanceSummary& d = c.published_distances;
  std::ostringstream j;
  j << "{\n"
    << "  \"positions_file\": " << JsonQuote(sources.positions) << ",\n"
    << "  \"times_file\": " << JsonQuote(sources.times) << ",\n"
    << "  \"pairs_file\": " << JsonQuote(sources.pairs) << ",\n"
    << "  \"rule\": {\"radius_m\": " << JsonNumber(c.rule.radius_m) << ", \"min_gap_s\": " << JsonNumber(c.rule.min_gap_s)
    << ", \"min_travel_m\": " << JsonNumber(c.rule.min_travel_m) << "},\n"
    << "  \"frames\": " << c.frames << ",\n"
    << "  \"positioned_frames\": " << c.positioned_frames << ",\n"
    << "  \"pose_pairs\": " << c.pose_pairs << ",\n"
    << "  \"pose_loop_frames\": " << c.pose_loop_frames << ",\n"
    << "  \"published_pairs\": " << c.published_pairs << ",\n"
    << "  \"published_query_frames\": " << c.published_query_frames << ",\n"
    << "  \"published_frames\": " << c.published_frames << ",\n"
    << "  \"published_true_loops\": " << c.published_true_loops << ",\n"
    << "  \"published_eligible_far\": " << c.published_eligible_far << ",\n"
    << "  \"published_not_eligible\": " << c.published_not_eligible() << ",\n"
    << "  \"published_too_close_in_time\": " << c.published_too_close_in_time << ",\n"
    << "  \"published_too_little_travel\": " << c.published_too_little_travel << ",\n"
    << "  \"published_without_position\": " << c.published_without_position << ",\n"
    << "  \"published_min_gap_s\": " << JsonNumber(c.published_min_gap_s) << ",\n"
    << "  \"published_min_travel_m\": " << JsonNumber(c.published_min_travel_m) << ",\n"
    << "  \"common_frames\": " << c.common_frames << ",\n"
    << "  \"pose_loop_frames_not_published\": " << c.pose_loop_frames_not_published << ",\n"
    << "  \"published_query_frames_not_pose_loops\": " << c.published_query_frames_not_pose_loops << ",\n"
    << "  \"published_distances\": {\"count\": " << d.count << ", \"min_m\": " << JsonNumber(d.min_m)
    << ", \"median_m\": " << JsonNumber(d.median_m) << ", \"p90_m\": " << JsonNumber(d.p90_m) << ", \"p95_m\": "
    << JsonNumber(d.p95_m) << ", \"max_m\": " << JsonNumber(d.max_m) << ", \"bin_m\": " << JsonNumber(d.bin_m)
    << ", \"histogram\": [";
  for (std::size_t k = 0; k < d.histogram.size(); ++k) j << (k ? ", " : "") << d.histogram[k];
  j << "], \"beyond\": " << d.beyond << "},\n  \"sweep\": [";
  for (std::size_t k = 0; k < c.sweep.size(); ++k) {
    const RadiusAgreement& a = c.sweep[k];
    j << (k ? ",\n" : "\n") << "    {\"radius_m\": " << JsonNumber(a.radius_m) << ", \"pose_pairs\": " << a.pose_pairs
      << ", \"pose_loop_frames\": " << a.pose_loop_frames << ", \"common_pairs\": " << a.common_pairs
      << ", \"common_frames\": " << a.common_frames << ", \"pair_f1\": " << JsonNumber(a.pair_f1)
      << ", \"frame_f1\": " << JsonNumber(a.frame_f1) << "}";
  }
  j << (c.sweep.empty() ? "" : "\n  ") << "],\n";
  auto best = [&](int index) { return index < 0 ? std::string("null") : JsonNumber(c.sweep[static_cast<std::size_t>(index)].radius_m); };
  j << "  \"best_pair_f1_radius_m\": " << best(c.best_pair_f1) << ",\n"
    << "  \"best_frame_f1_radius_m\": " << best(c.best_frame_f1) << "\n}\n";
  return j.str();
}

}  // namespace loopdetect::cli
