// loopdetect bench detector: the per-frame cost of the whole pipeline on a real sequence, beside
// ORB extraction alone measured in the same run, and query time as the database grows, beside a
// brute-force scan of every stored bag of words.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <optional>

#include "loopdetect/config.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/loop_detector.h"
#include "tools/add_times.h"
#include "tools/bench_detector.h"
#include "tools/feature_pipeline.h"
#include "tools/feature_cache.h"
#include "tools/progress_bar.h"
#include "tools/reference_query.h"
#include "tools/run_outputs.h"
#include "tools/run_setup.h"

namespace loopdetect::cli {
namespace {

using internal::MillisecondsSince;
using internal::SteadyClock;
using internal::UpperMedian;

// Wall time of replaying every frame through the detector, extraction included.
double ReplayWallMs(const RunConfig& config, const Dataset& dataset, const std::shared_ptr<const Vocabulary>& vocabulary,
                    bool pipelined, std::size_t max_ahead, int workers, std::vector<DetectionResult>* results) {
  LoopDetector detector(MakeRunIndex(config, vocabulary), config.detector, config.features, dataset.intrinsics());
  const auto start = SteadyClock::now();
  FeaturePipeline pipeline(dataset, config.features, pipelined, 0, max_ahead, workers);
  ProgressBar bar(pipelined ? "pipelined" : "sequential", dataset.size());
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    FeaturePipeline::Item item = pipeline.Next(i);
    RecordResult(detector, detector.Process(std::move(item.features), dataset.frame(i).timestamp_s, FrameOdometry(dataset.frame(i)), item.ms), results);
    bar.Update(i + 1);
  }
  bar.Finish();
  return MillisecondsSince(start);
}

// Wall time of decoding and extracting every frame on one thread.
double ExtractionWallMs(const RunConfig& config, const Dataset& dataset) {
  const FeatureExtractor extractor(config.features);
  ProgressBar bar("decode + orb", dataset.size());
  const auto start = SteadyClock::now();
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    extractor.Extract(dataset.LoadImage(i));
    bar.Update(i + 1);
  }
  bar.Finish();
  return MillisecondsSince(start);
}

// Wall time of decoding every frame alone (no extraction), one thread.
double DecodeWallMs(const Dataset& dataset) {
  ProgressBar bar("decode", dataset.size());
  const auto start = SteadyClock::now();
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    dataset.LoadImage(i);
    bar.Update(i + 1);
  }
  bar.Finish();
  return MillisecondsSince(start);
}

// Query time as the database grows (bags of the sequence's frames, added in turn, again from the
// first when the sequence is shorter than the database), beside two baselines in the same run:
// the query before the flat-array rewrite (tools/reference_query.h, whose results must be
// identical) and a brute-force scan of every stored bag of words (at the sizes up to
// --brute-max). The passes of the two implementations alternate, so that a machine whose speed
// drifts slows both. False when a result differs from the reference's.
bool QueryBench(const DetectorBenchArgs& args, const RunConfig& config, const std::shared_ptr<const Vocabulary>& shared_vocabulary,
                const std::vector<Features>& features) {
  const Vocabulary& vocabulary = *shared_vocabulary;
  std::vector<BowVector> bows(features.size());
  std::vector<FeatureVector> fvs(features.size());
  for (std::size_t i = 0; i < features.size(); ++i)
    vocabulary.Transform(features[i].descriptors, config.detector.direct_index_levels_up, &bows[i], &fvs[i]);
  if (bows.empty()) return true;
  Database database(shared_vocabulary, config.detector.direct_index_levels_up);
  ReferenceQueryIndex reference(vocabulary.num_words(), vocabulary.scoring());
  std::printf("\nquery time vs database size (median of %d queries, ms; max_db_results %d)\n", args.queries,
              config.detector.max_db_results);
  std::printf("  %8s %12s %10s %14s %8s %10s %9s %10s %12s %10s %10s %10s\n", "frames", "postings", "query", "before (ref)", "ratio", "brute",
              "ratio", "results", "slowest add", "at frame", "p99 add", "re-layout");
  bool all_same = true;
  std::size_t next = 0;
  for (int target : args.database_sizes) {
    AddTimes add_times;  // since the previous size: the slowest are those that re-lay the index out
    while (database.size() < static_cast<std::size_t>(target)) {
      const auto start = SteadyClock::now();
      const FrameId added = database.Add(bows[next % bows.size()], fvs[next % fvs.size()]);
      add_times.Record(added, MillisecondsSince(start));
      reference.Add(bows[next % bows.size()]);
      ++next;
    }
    // The detector's query: every frame up to a little before the newest (its dislocal window).
    std::vector<std::pair<std::size_t, std::int64_t>> queries;  // (bag, max_frame)
    for (int q = 0; q < args.queries; ++q)
      queries.emplace_back((static_cast<std::size_t>(q) * 7919) % bows.size(), static_cast<std::int64_t>(database.size()) - 1 - (q % 2 == 0 ? 0 : 20));
    // Passes over all the queries, one implementation at a time (two passes each, in the order
    // new, old, old, new), so that neither finds the postings of the same query cached by the other.
    std::vector<double> indexed, before, brute;
    bool same = true;
    std::vector<std::vector<QueryResult>> expected(queries.size());
    for (int pass = 0; pass < 4; ++pass) {
      const bool old = pass == 1 || pass == 2;
      for (std::size_t q = 0; q < queries.size(); ++q) {
        const BowVector& query = bows[queries[q].first];
        const auto start = SteadyClock::now();
        auto results = old ? reference.Query(query, config.detector.max_db_results, queries[q].second)
                           : database.Query(query, config.detector.max_db_results, queries[q].second);
        (old ? before : indexed).push_back(MillisecondsSince(start));
        if (pass == 0) expected[q] = std::move(results);
        else same = same && results == expected[q];
      }
    }
    for (std::size_t q = 0; target <= args.brute_max && q < std::max<std::size_t>(3, queries.size() / 10); ++q) {  // slow: fewer repeats
      const BowVector& query = bows[queries[q].first];
      const auto start = SteadyClock::now();
      double best = 0.0;
      for (std::size_t f = 0; f < database.size(); ++f) best = std::max(best, vocabulary.Score(query, bows[f % bows.size()]));
      brute.push_back(MillisecondsSince(start));
      if (expected[q].empty() || best <= 0.0) std::cerr << "warning: empty query result\n";
    }
    all_same = all_same && same;
    const double ms = UpperMedian(indexed), ref_ms = UpperMedian(before);
    if (brute.empty())
      std::printf("  %8zu %12zu %10.3f %14.3f %7.2fx %10s %9s %10s %9.3f ms %10zu %7.3f ms %10s\n", database.size(), database.num_postings(), ms,
                  ref_ms, ref_ms / std::max(1e-9, ms), "-", "-", same ? "identical" : "DIFFER", add_times.max_ms(), add_times.max_frame(),
                  add_times.p99_ms(), database.relayout_in_progress() ? "running" : "-");
    else
      std::printf("  %8zu %12zu %10.3f %14.3f %7.2fx %10.3f %8.0fx %10s %9.3f ms %10zu %7.3f ms %10s\n", database.size(), database.num_postings(),
                  ms, ref_ms, ref_ms / std::max(1e-9, ms), UpperMedian(brute), UpperMedian(brute) / std::max(1e-9, ms),
                  same ? "identical" : "DIFFER", add_times.max_ms(), add_times.max_frame(), add_times.p99_ms(),
                  database.relayout_in_progress() ? "running" : "-");
    std::fflush(stdout);
  }
  return all_same;
}

}  // namespace

BaselineFrameTimes ReadBaselineFrameTimes(const std::string& path) {
  const std::vector<internal::TextRow> rows = internal::ReadTextRows(path, ',');
  if (rows.empty()) throw FormatError(path + ": empty (expected a header with orb_ms and detect_ms, then a row per frame)");
  const std::vector<std::string>& header = rows[0].fields;
  const auto column = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw FormatError(internal::AtLine(path, rows[0].line, std::string("no column ") + name + " in the header"));
    return static_cast<int>(it - header.begin());
  };
  const int orb = column("orb_ms"), detect = column("detect_ms");
  std::vector<double> orb_ms, detect_ms;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    orb_ms.push_back(internal::FieldAsDouble(path, rows[r], orb, "orb_ms"));
    detect_ms.push_back(internal::FieldAsDouble(path, rows[r], detect, "detect_ms"));
    if (orb_ms.back() < 0.0 || detect_ms.back() < 0.0)
      throw FormatError(internal::AtLine(path, rows[r].line, "negative time"));
  }
  if (orb_ms.empty()) throw FormatError(path + ": a header but no frames");
  const BaselineFrameTimes times{orb_ms.size(), UpperMedian(orb_ms), UpperMedian(detect_ms)};
  if (times.orb_ms <= 0.0) throw FormatError(path + ": the median orb_ms is 0 (times in ms expected)");
  return times;
}

int RunDetectorBench(const DetectorBenchArgs& args) {
  std::vector<std::string> overrides = args.common.sets;  // --dataset-root and --sequence win over a --set
  AppendDatasetOverrides(args.common, &overrides);
  if (args.max_frames > 0) overrides.push_back("dataset.max_frames=" + std::to_string(args.max_frames));
  const RunConfig config = LoadRunConfig(args.common.config, overrides);
  RequireOrbFeatures(config, "loopdetect bench detector");
  const Dataset dataset = Dataset::Open(config.dataset);
  std::optional<BaselineFrameTimes> baseline;
  if (!args.dloopdetector_times.empty()) {
    baseline = ReadBaselineFrameTimes(args.dloopdetector_times);
    if (baseline->frames != dataset.size())
      throw InvalidArgumentError(args.dloopdetector_times + ": " + std::to_string(baseline->frames) + " frames, the dataset has " +
                                 std::to_string(dataset.size()) + " (the comparison needs the same frames)");
  }
  // --query-only with --cache: the features (and a vocabulary trained on them) from the cache that
  // `run --cache` fills, so that the query benchmark starts in seconds.
  std::string feature_key;
  std::optional<std::vector<Features>> cached;
  if (!args.cache.empty()) {
    feature_key = FeatureCacheKey(dataset, config.features);
    cached = LoadCachedFeatures(args.cache, feature_key, dataset.size());
    std::cerr << "features: " << (cached ? "from the cache" : "not cached") << " (key " << feature_key << ")\n";
  }
  std::shared_ptr<const Vocabulary> vocabulary;
  if (config.index.method == IndexMethod::kVocabularyTree) {
    if (!args.common.vocabulary.empty()) {
      auto loaded = std::make_shared<Vocabulary>(Vocabulary::Load(args.common.vocabulary));
      CheckDirectIndexLevel(config, *loaded, args.common.vocabulary);
      vocabulary = std::move(loaded);
    } else if (args.query_only) {
      vocabulary = RunVocabulary(config, dataset, args.cache, feature_key, cached ? &*cached : nullptr);
    } else {
      throw InvalidArgumentError("bench detector: index.method vocabulary_tree needs --vocab FILE");
    }
  }
  if (args.query_only && !vocabulary) throw InvalidArgumentError("bench detector: --query-only needs index.method vocabulary_tree");
  if (!vocabulary && !args.common.vocabulary.empty())
    std::cerr << "warning: --vocab " << args.common.vocabulary << " is not used by index.method " << ToString(config.index.method) << "\n";
  std::cerr << "bench detector: " << dataset.size() << " frames, index " << ToString(config.index.method);
  if (vocabulary) std::cerr << ", vocabulary " << vocabulary->num_words() << " words";
  std::cerr << "\n";
  if (args.query_only) {
    std::vector<Features> features;
    if (cached) {
      features = std::move(*cached);
    } else {
      const FeatureExtractor extractor(config.features);
      ProgressBar bar("orb", dataset.size());
      for (std::size_t i = 0; i < dataset.size(); ++i) {
        features.push_back(extractor.Extract(dataset.LoadImage(i)));
        bar.Update(i + 1);
      }
      bar.Finish();
    }
    return QueryBench(args, config, vocabulary, features) ? 0 : 1;
  }

  // 1. ORB extraction alone, one thread, and the features for the query benchmark.
  std::vector<double> orb_ms;
  std::vector<Features> features;
  {
    const FeatureExtractor extractor(config.features);
    ProgressBar bar("orb only", dataset.size());
    for (std::size_t i = 0; i < dataset.size(); ++i) {
      const cv::Mat image = dataset.LoadImage(i);
      const auto start = SteadyClock::now();
      features.push_back(extractor.Extract(image));
      orb_ms.push_back(MillisecondsSince(start));
      bar.Update(i + 1);
    }
    bar.Finish();
  }
  // 2. The whole pipeline, sequential and pipelined (must decide identically), between two
  // timings of decoding + ORB alone: their mean is the baseline, which absorbs a machine whose
  // speed drifts during the run (seen here: up to 1.1x between the two).
  const double orb_wall_before_ms = ExtractionWallMs(config, dataset);
  // The pipelined replay runs twice: with run.pipeline_frames and run.extraction_threads, and with
  // the 2-frame queue and one extraction thread of earlier versions (their baseline, same run).
  std::vector<DetectionResult> sequential, pipelined, pipelined2;
  const double sequential_ms = ReplayWallMs(config, dataset, vocabulary, false, 1, 1, &sequential);
  const double pipelined_ms =
      ReplayWallMs(config, dataset, vocabulary, true, config.pipeline_frames, config.extraction_threads, &pipelined);
  const double pipelined2_ms = ReplayWallMs(config, dataset, vocabulary, true, 2, 1, &pipelined2);
  const double orb_wall_after_ms = ExtractionWallMs(config, dataset);
  const double orb_wall_ms = 0.5 * (orb_wall_before_ms + orb_wall_after_ms);
  const double decode_wall_ms = baseline ? DecodeWallMs(dataset) : 0.0;
  const auto same_decisions = [&](const std::vector<DetectionResult>& other) {
    if (other.size() != sequential.size()) return false;
    for (std::size_t i = 0; i < sequential.size(); ++i)
      if (sequential[i].status != other[i].status || sequential[i].match != other[i].match) return false;
    return true;
  };
  const bool identical = same_decisions(pipelined) && same_decisions(pipelined2);
  // Two estimates from the sequential run's per-frame times, to tell where the pipelined time
  // goes: in lockstep (extraction of frame t + 1 beside the detector's work on frame t, neither
  // runs ahead) each step costs the slower of the two; with an unbounded queue the run costs the
  // larger of the two sums. Both are optimistic by whatever the two threads take from each other
  // (cache, memory bandwidth, the verification's own threads).
  double extraction_sum_ms = 0.0, detector_sum_ms = 0.0, lockstep_ms = 0.0;
  for (std::size_t i = 0; i < sequential.size(); ++i) {
    const double detector_ms = sequential[i].times.total_ms - sequential[i].times.features_ms;
    const double next_extraction_ms = i + 1 < sequential.size() ? sequential[i + 1].times.features_ms : 0.0;
    extraction_sum_ms += sequential[i].times.features_ms;
    detector_sum_ms += detector_ms;
    lockstep_ms += std::max(detector_ms, next_extraction_ms);
  }
  if (!sequential.empty()) lockstep_ms += sequential[0].times.features_ms;
  std::vector<double> stage[5];
  for (const DetectionResult& r : pipelined) {
    stage[0].push_back(r.times.transform_ms);
    stage[1].push_back(r.times.query_ms);
    stage[2].push_back(r.times.islands_ms);
    stage[3].push_back(r.times.verification_ms);
    stage[4].push_back(r.times.total_ms - r.times.features_ms);
  }

  std::printf("\nper-frame cost over %zu frames (median ms)\n", dataset.size());
  std::printf("  ORB extraction alone             %8.3f   (decoding + ORB: wall %.1f ms/frame before the replays, %.1f after)\n",
              UpperMedian(orb_ms), orb_wall_before_ms / dataset.size(), orb_wall_after_ms / dataset.size());
  std::printf("  transform                        %8.3f\n", UpperMedian(stage[0]));
  std::printf("  query                            %8.3f\n", UpperMedian(stage[1]));
  std::printf("  islands + temporal               %8.3f\n", UpperMedian(stage[2]));
  std::printf("  verification (p95 %.3f)          %8.3f\n", stage[3].empty() ? 0.0 : [&] {
    auto v = stage[3];
    std::sort(v.begin(), v.end());
    return v[v.size() * 95 / 100];
  }(), UpperMedian(stage[3]));
  std::printf("  detector without ORB             %8.3f\n", UpperMedian(stage[4]));
  std::printf("  wall per frame, sequential       %8.3f   = %.2fx ORB alone\n", sequential_ms / dataset.size(), sequential_ms / orb_wall_ms);
  std::printf("  wall per frame, pipelined        %8.3f   = %.2fx ORB alone  (%d-frame queue, %d extraction threads; decisions %s)\n",
              pipelined_ms / dataset.size(), pipelined_ms / orb_wall_ms, config.pipeline_frames, config.extraction_threads,
              identical ? "identical" : "DIFFER");
  std::printf("  wall per frame, pipelined        %8.3f   = %.2fx ORB alone  (2-frame queue, 1 extraction thread: before)\n",
              pipelined2_ms / dataset.size(), pipelined2_ms / orb_wall_ms);
  std::printf("  estimates from the sequential times: lockstep %.2fx, unbounded queue %.2fx ORB alone\n",
              lockstep_ms / orb_wall_ms, std::max(extraction_sum_ms, detector_sum_ms) / orb_wall_ms);
  if (baseline) {
    // In units of each system's own ORB median (both run OpenCV's ORB with the same settings),
    // since the baseline's times come from another run. Decoding is taken out of ours: the
    // baseline's orb_ms does not hold it.
    const double n = static_cast<double>(dataset.size());
    const double ours_ms = std::max(0.0, pipelined_ms - decode_wall_ms) / n;
    const double ours_orb = ours_ms / UpperMedian(orb_ms);
    const double theirs_orb = (baseline->orb_ms + baseline->detect_ms) / baseline->orb_ms;
    std::printf("\nagainst DLoopDetector (%s, medians)\n", args.dloopdetector_times.c_str());
    std::printf("  DLoopDetector: ORB %.2f + detection %.2f ms a frame  = %.2f x its ORB\n", baseline->orb_ms, baseline->detect_ms,
                theirs_orb);
    std::printf("  loopdetect pipelined without decoding (%.2f ms a frame): %.2f ms  = %.2f x its ORB\n", decode_wall_ms / n,
                ours_ms, ours_orb);
    std::printf("  loopdetect is %.2fx faster per frame\n", theirs_orb / std::max(1e-9, ours_orb));
  }
  // 3. Query time as the database grows; the other methods: `bench index`.
  if (!vocabulary) return identical ? 0 : 1;
  const bool same = QueryBench(args, config, vocabulary, features);
  return identical && same ? 0 : 1;
}

}  // namespace loopdetect::cli
