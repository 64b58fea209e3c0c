// loopdetect sweep: runs a grid of decision settings over one sequence. Features, the vocabulary,
// bags of words and database queries do not depend on the decision thresholds: they are computed
// once (features and vocabulary also cached on disk with --cache) and shared, as are geometric
// verifications per (query, candidate) pair, so a 12-value sweep costs little more than one run.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <optional>
#include <sstream>

#include "loopdetect/config.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/dataset.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "loopdetect/pr_curve.h"
#include "tools/commands.h"
#include "tools/common_run_options.h"
#include "tools/feature_cache.h"
#include "tools/feature_pipeline.h"
#include "tools/plots.h"
#include "tools/progress_bar.h"
#include "tools/report.h"
#include "tools/run_outputs.h"
#include "tools/run_setup.h"
#include "tools/sweep_command.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

struct SweepArgs {
  CommonRunArguments common;
  SweepRequest request;  // all but config and overrides (from `common`)
};

// What BuildGroundTruth reads of a setting (the dataset aside) is the same in both.
bool SameGroundTruthInputs(const RunConfig& a, const RunConfig& b) {
  static_assert(sizeof(GroundTruthOptions) == 3 * sizeof(double), "compare every GroundTruthOptions field");
  return a.ground_truth_pairs == b.ground_truth_pairs && a.ground_truth.radius_m == b.ground_truth.radius_m &&
         a.ground_truth.min_gap_s == b.ground_truth.min_gap_s && a.ground_truth.min_travel_m == b.ground_truth.min_travel_m;
}

std::string Json(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}

Dataset OpenSweepDataset(const RunConfig& base) {
  Dataset dataset = Dataset::Open(base.dataset);
  for (const std::string& w : dataset.warnings()) std::cerr << "warning: " << w << "\n";
  if (dataset.size() == 0) throw IoError(base.dataset.root + ": the dataset has no frames");
  return dataset;
}

}  // namespace

SweepParam ParseSweepParam(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw InvalidArgumentError("--param " + text + ": expected key=start:stop:step or key=v1,v2,...");
  SweepParam p{text.substr(0, eq), {}};
  const std::string spec = text.substr(eq + 1);
  const std::string section = p.key.substr(0, p.key.find('.'));
  if (section != "detector" && section != "verification" && section != "ground_truth")
    throw InvalidArgumentError("--param " + p.key + ": only detector.*, verification.* and ground_truth.* keys can be swept "
                               "(features and vocabularies need separate runs)");
  if (std::count(spec.begin(), spec.end(), ':') == 2) {
    double start = 0, stop = 0, step = 0;
    char tail = 0;
    if (std::sscanf(spec.c_str(), "%lf:%lf:%lf%c", &start, &stop, &step, &tail) != 3 || !(step > 0) || stop < start)
      throw InvalidArgumentError("--param " + text + ": expected start:stop:step with step > 0 and stop >= start");
    const auto count = static_cast<long>(std::floor((stop - start) / step + 1e-9)) + 1;
    if (count > 1000) throw InvalidArgumentError("--param " + text + ": more than 1000 values");
    for (long i = 0; i < count; ++i) p.values.push_back(FormatNumber("%.10g", start + static_cast<double>(i) * step));
  } else {
    std::stringstream list(spec);
    std::string v;
    while (std::getline(list, v, ',')) p.values.push_back(v);
  }
  if (p.values.empty()) throw InvalidArgumentError("--param " + text + ": no values");
  return p;
}

std::vector<std::vector<std::string>> SweepGrid(const std::vector<SweepParam>& params) {
  std::vector<std::vector<std::string>> grid = {{}};
  for (const SweepParam& p : params) {
    std::vector<std::vector<std::string>> next;
    for (const auto& row : grid)
      for (const std::string& v : p.values) {
        next.push_back(row);
        next.back().push_back(v);
      }
    grid = std::move(next);
  }
  return grid;
}

SweepSequence::SweepSequence(const RunConfig& base, const std::string& cache_dir)
    : base_(base), dataset_(OpenSweepDataset(base)), replay_(MakeReplayCache()) {
  const std::string feature_key = FeatureCacheKey(dataset_, base_.features);
  std::optional<std::vector<Features>> features;
  if (!cache_dir.empty()) features = LoadCachedFeatures(cache_dir, feature_key, dataset_.size());
  if (!features) {
    features.emplace();
    FeaturePipeline pipeline(dataset_, base_.features, base_.pipelined, 0, base_.pipeline_frames, base_.extraction_threads);
    ProgressBar bar("features", dataset_.size());
    for (std::size_t i = 0; i < dataset_.size(); ++i) {
      features->push_back(pipeline.Next(i).features);
      bar.Update(i + 1);
    }
    bar.Finish();
    if (!cache_dir.empty()) SaveCachedFeatures(cache_dir, feature_key, *features);
  }
  features_ = std::move(*features);
  vocabulary_ = RunVocabulary(base_, dataset_, cache_dir, feature_key, &features_);
}

void SweepSequence::CheckSetting(const RunConfig& c) const {
  if (c.index.method != base_.index.method) throw InvalidArgumentError("sweep: index.method cannot be swept (one sweep per method)");
  if (vocabulary_)
    CheckDirectIndexLevel(c, *vocabulary_, base_.vocabulary.file.empty() ? "the vocabulary trained on the sequence" : base_.vocabulary.file);
}

std::vector<DetectionResult> SweepSequence::Replay(const RunConfig& c, int parallel_settings,
                                                   const std::function<void()>& frame_done) const {
  LoopDetectorOptions options = c.detector;
  // Settings side by side share the cores with the threads inside their verifications: each
  // gets at most its share (the result is the same for any thread count).
  if (parallel_settings > 1)
    options.verification.num_threads = std::max(1, std::min(internal::ResolveThreads(options.verification.num_threads),
                                                            internal::ResolveThreads(0) / parallel_settings));
  LoopDetector detector(MakeRunIndex(c, vocabulary_), options, c.features, dataset_.intrinsics());
  detector.UseReplayCache(replay_);
  std::vector<DetectionResult> results;
  results.reserve(dataset_.size());
  for (std::size_t i = 0; i < dataset_.size(); ++i) {
    RecordResult(detector, detector.Process(features_[i], dataset_.frame(i).timestamp_s, FrameOdometry(dataset_.frame(i))), &results);
    if (frame_done) frame_done();
  }
  return results;
}

DetectionMetrics SweepSequence::Evaluate(const RunConfig& setting, std::string* ground_truth_source) const {
  CheckSetting(setting);
  std::string source;
  const auto truth = BuildGroundTruth(setting, dataset_, &source);
  if (!truth) throw IoError(base_.dataset.root + ": sweep needs ground truth (poses or ground_truth.pairs_file)");
  if (ground_truth_source) *ground_truth_source = source;
  const std::vector<DetectionResult> results = Replay(setting);
  return loopdetect::Evaluate(DetectedPairs(results), static_cast<int>(results.size()), *truth);
}

std::string SweepSettingText(const std::vector<SweepParam>& params, const std::vector<std::string>& values) {
  std::string setting;
  for (std::size_t p = 0; p < params.size(); ++p) setting += (p ? " " : "") + params[p].key + "=" + values.at(p);
  return setting;
}

int SweepShownSetting(const PrSummary& summary) {
  return summary.best_recall_at_full_precision_index >= 0 ? summary.best_recall_at_full_precision_index : summary.best_f1_index;
}

void WriteSweepTables(const std::string& out, const RunConfig& base, const SweepResult& result) {
  const std::vector<SweepParam>& params = result.params;
  const auto& grid = result.grid;
  const std::vector<PrPoint>& points = result.points;
  const PrSummary& summary = result.summary;
  if (points.empty() || grid.size() != points.size()) throw InvalidArgumentError("sweep outputs: no settings, or a grid row per point missing");
  std::filesystem::create_directories(out);
  std::vector<std::string> labels;
  for (const auto& values : grid) {
    std::string label;
    for (std::size_t p = 0; p < params.size(); ++p) label += (p ? "," : "") + values.at(p);
    labels.push_back(label);
  }
  std::ostringstream csv;
  for (const SweepParam& p : params) csv << p.key << ',';
  // The false-loop bands come after the columns that were there first, so that readers by position keep working.
  csv << "tp,fp,fn,precision,recall,f1,fp_radius_to_6m,fp_6_to_10m,fp_10_to_25m,fp_beyond_25m,fp_unknown\n";
  for (std::size_t s = 0; s < points.size(); ++s) {
    for (const std::string& v : grid[s]) csv << v << ',';
    const DetectionMetrics& m = points[s].metrics;
    const FalseLoopBands& b = m.fp_bands;
    char row[256];
    std::snprintf(row, sizeof(row), "%d,%d,%d,%.6f,%.6f,%.6f,%d,%d,%d,%d,%d\n", m.tp, m.fp, m.fn, m.precision, m.recall, m.f1,
                  b.radius_to_6m, b.from_6_to_10m, b.from_10_to_25m, b.beyond_25m, b.unknown);
    csv << row;
  }
  internal::WriteFileAtomically(out + "/pr.csv", csv.str());
  auto setting_of = [&](int index) { return index < 0 ? std::string("null") : Json(points[static_cast<std::size_t>(index)].setting); };
  std::ostringstream json;
  json << "{\n  \"settings\": " << points.size()
       << ",\n  \"best_recall_at_full_precision\": " << FormatNumber("%.10g", summary.best_recall_at_full_precision)
       << ",\n  \"best_recall_at_full_precision_setting\": " << setting_of(summary.best_recall_at_full_precision_index)
       << ",\n  \"best_f1\": " << FormatNumber("%.10g", summary.best_f1)
       << ",\n  \"best_f1_setting\": " << setting_of(summary.best_f1_index)
       << ",\n  \"area_under_pr_curve\": " << FormatNumber("%.10g", summary.area_under_curve)
       << ",\n  \"ground_truth\": " << Json(result.ground_truth)
       << ",\n  \"seconds\": " << FormatNumber("%.10g", result.seconds)
       << ",\n  \"verifications\": " << result.replay.verifications
       << ",\n  \"verifications_reused\": " << result.replay.reused << "\n}\n";
  internal::WriteFileAtomically(out + "/summary.json", json.str());
  const std::string name = std::filesystem::path(base.dataset.root).filename().string();
  WritePrPlot(out + "/pr.png", "precision / recall over " + params[0].key + " (" + name + ")", points, labels);
  internal::WriteFileAtomically(out + "/config.yaml", ConfigToYaml(base));
  WriteSweepReport(out, base, points, summary, SweepShownSetting(summary), result.seconds);
}

void WriteSweepSequenceFiles(const std::string& out, const SweepSequence& sequence, const std::string& setting_text,
                             const std::vector<DetectionResult>& results, const std::optional<GroundTruth>& truth) {
  std::filesystem::create_directories(out);
  SaveTrainedVocabulary(sequence.base(), sequence.vocabulary(), out);
  WriteTrajectoryPlot(out + "/trajectory.png", "loops at " + setting_text, sequence.dataset(), results, truth);
}

SweepResult RunSweepJob(const SweepRequest& args, std::ostream* out) {
  SweepResult result;
  std::vector<SweepParam>& params = result.params;
  for (const std::string& text : args.params) params.push_back(ParseSweepParam(text));
  if (params.empty()) throw InvalidArgumentError("sweep needs at least one --param");
  const RunConfig base = LoadRunConfig(args.config, args.overrides);
  RequireOrbFeatures(base, "loopdetect sweep");
  result.grid = SweepGrid(params);
  const auto& grid = result.grid;
  // Every setting is checked before any work starts.
  std::vector<RunConfig> configs;
  for (const auto& values : grid) {
    RunConfig c = base;
    for (std::size_t p = 0; p < params.size(); ++p) SetConfigValue(&c, params[p].key, values[p], "--param");
    CheckRunConfig(c, "--param " + params[0].key);
    configs.push_back(c);
  }
  if (!args.out.empty()) std::filesystem::create_directories(args.out);
  const auto start = internal::SteadyClock::now();

  const SweepSequence sequence(base, args.cache);
  const Dataset& dataset = sequence.dataset();
  for (const RunConfig& c : configs) sequence.CheckSetting(c);

  // Every setting's ground truth, before the detector runs: built once for the settings that
  // share its inputs (all of them unless a ground_truth.* key is swept) and kept for the scoring.
  std::vector<std::optional<GroundTruth>> truths;
  std::vector<std::string> truth_sources;
  std::vector<std::size_t> truth_of(configs.size());
  for (std::size_t s = 0; s < configs.size(); ++s) {
    std::size_t same = 0;
    while (same < s && !SameGroundTruthInputs(configs[same], configs[s])) ++same;
    if (same < s) {
      truth_of[s] = truth_of[same];
      continue;
    }
    std::string source;
    auto g = BuildGroundTruth(configs[s], dataset, &source);
    if (!g) throw IoError(base.dataset.root + ": sweep needs ground truth (poses or ground_truth.pairs_file)");
    truth_of[s] = truths.size();
    truths.push_back(std::move(g));
    truth_sources.push_back(source);
  }
  // Settings run on all cores, sharing the replay cache; each setting's result depends only on
  // its own configuration, so the thread count changes the time, never the output.
  std::vector<std::vector<DetectionResult>> results(configs.size());
  ProgressBar bar("sweep", configs.size() * dataset.size());
  std::atomic<std::size_t> frames_done{0};
  const int setting_threads = internal::ResolveThreads(args.threads);
  const int parallel_settings = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(setting_threads), configs.size()));
  internal::ParallelForChunks(configs.size(), setting_threads, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t s = begin; s < end; ++s) {
      results[s] = sequence.Replay(configs[s], parallel_settings, [&] { bar.Update(++frames_done); });
    }
  });
  bar.Finish();
  std::vector<PrPoint>& points = result.points;
  for (std::size_t s = 0; s < configs.size(); ++s)
    points.push_back({SweepSettingText(params, grid[s]),
                      Evaluate(DetectedPairs(results[s]), static_cast<int>(results[s].size()), *truths[truth_of[s]])});
  const double seconds = internal::SecondsSince(start);
  result.summary = SummarisePr(points);
  const PrSummary& summary = result.summary;
  result.ground_truth = truth_sources[truth_of.back()];
  result.seconds = seconds;
  result.replay = sequence.replay_stats();

  if (!args.out.empty()) {
    WriteSweepTables(args.out, base, result);
    const auto shown = static_cast<std::size_t>(SweepShownSetting(summary));
    WriteSweepSequenceFiles(args.out, sequence, points[shown].setting, results[shown], truths[truth_of[shown]]);
  }
  if (!out) return result;

  *out << "loopdetect sweep: " << points.size() << " settings over " << dataset.size() << " frames of " << base.dataset.root
       << " in " << FormatNumber("%.10g", std::round(seconds * 10) / 10) << " s (" << result.replay.verifications
       << " verifications, " << result.replay.reused << " reused)\n";
  for (std::size_t s = 0; s < points.size(); ++s) {
    const DetectionMetrics& m = points[s].metrics;
    const char* format = "  %-40s TP %4d FP %4d FN %4d  precision %.4f recall %.4f F1 %.4f\n";
    std::string line(static_cast<std::size_t>(std::snprintf(nullptr, 0, format, points[s].setting.c_str(), m.tp, m.fp, m.fn,
                                                             m.precision, m.recall, m.f1)) + 1, '\0');
    std::snprintf(line.data(), line.size(), format, points[s].setting.c_str(), m.tp, m.fp, m.fn, m.precision, m.recall, m.f1);
    line.pop_back();
    *out << line;
  }
  if (summary.best_recall_at_full_precision_index >= 0) {
    *out << "  best recall at 100% precision: " << FormatNumber("%.10g", summary.best_recall_at_full_precision) << " ("
         << points[static_cast<std::size_t>(summary.best_recall_at_full_precision_index)].setting << ")\n";
  } else {
    *out << "  no setting reaches 100% precision\n";
  }
  *out << "  best F1: " << FormatNumber("%.10g", summary.best_f1) << " ("
       << points[static_cast<std::size_t>(summary.best_f1_index)].setting << "), area under the PR curve "
       << FormatNumber("%.10g", summary.area_under_curve) << "\n";
  return result;
}

namespace {

int RunSweep(const SweepArgs& args) {
  SweepRequest request = args.request;
  request.config = args.common.config;
  request.overrides = CommonOverrides(args.common);
  RunSweepJob(request, &std::cout);
  return kExitOk;
}

}  // namespace

void AddSweepCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* sweep = app.add_subcommand("sweep", "Precision/recall over a grid of detector settings, sharing all threshold-independent work");
  CommonRunOptionsHelp help;
  help.set = "Overrides any key for every setting (repeatable)";
  AddCommonRunOptions(*sweep, &args->common, help);
  sweep->add_option("--param", args->request.params, "key=start:stop:step or key=v1,v2,... (repeatable: a grid)")->required();
  sweep->add_option("--cache", args->request.cache, "Cache folder for features and in-sequence vocabularies");
  sweep->add_option("--out", args->request.out, "Output folder")->required();
  sweep->add_option("--threads", args->request.threads, "Settings run in parallel (0 = all cores)")->capture_default_str();
  sweep->callback([action, args] { *action = [args] { return RunSweep(*args); }; });
}

}  // namespace loopdetect::cli
