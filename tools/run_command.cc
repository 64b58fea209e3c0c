// loopdetect run: the main job. Replays a dataset through the detector and writes loops.csv,
// metrics.json (when the ground truth is known), timing.json, config.yaml and a summary.
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "loopdetect/config.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "loopdetect/core/checksum.h"
#include "tools/commands.h"
#include "tools/feature_cache.h"
#include "tools/feature_pipeline.h"
#include "tools/progress_bar.h"
#include "tools/report.h"
#include "tools/run_outputs.h"
#include "tools/run_setup.h"

namespace loopdetect::cli {
namespace {

struct RunArgs {
  std::string config;
  std::string dataset_root;
  std::string sequence;
  std::string vocabulary;
  std::vector<std::string> sets;
  std::string out;
  std::string cache;
};


int RunDetector(const RunArgs& args) {
  std::vector<std::string> overrides;
  if (!args.dataset_root.empty()) overrides.push_back("dataset.root=" + args.dataset_root);
  if (!args.sequence.empty()) overrides.push_back("dataset.sequence=" + args.sequence);
  if (!args.vocabulary.empty()) overrides.push_back("vocabulary.file=" + args.vocabulary);
  overrides.insert(overrides.end(), args.sets.begin(), args.sets.end());
  const RunConfig config = LoadRunConfig(args.config, overrides);
  std::filesystem::create_directories(args.out);
  const auto wall_start = std::chrono::steady_clock::now();

  const Dataset dataset = Dataset::Open(config.dataset);
  for (const std::string& w : dataset.warnings()) std::cerr << "warning: " << w << "\n";
  if (dataset.size() == 0) throw IoError(config.dataset.root + ": the dataset has no frames");
  std::cerr << "dataset: " << dataset.size() << " frames from " << config.dataset.root << "\n";

  std::string feature_key;
  std::optional<std::vector<Features>> cached;
  if (!args.cache.empty()) {
    feature_key = FeatureCacheKey(dataset, config.features);
    cached = LoadCachedFeatures(args.cache, feature_key, dataset.size());
    std::cerr << "features: " << (cached ? "from the cache" : "not cached yet") << " (key " << feature_key << ")\n";
  }
  const std::shared_ptr<const Vocabulary> vocabulary =
      RunVocabulary(config, dataset, args.out, args.cache, feature_key, cached ? &*cached : nullptr);

  LoopDetector detector(vocabulary, config.detector, config.features, dataset.intrinsics());
  std::vector<DetectionResult> results;
  results.reserve(dataset.size());
  {
    std::optional<FeaturePipeline> pipeline;
    if (!cached) pipeline.emplace(dataset, config.features, config.pipelined);
    std::vector<Features> to_cache;
    ProgressBar bar("detect", dataset.size());
    for (std::size_t i = 0; i < dataset.size(); ++i) {
      FeaturePipeline::Item item;
      if (cached) {
        item.features = (*cached)[i];
      } else {
        item = pipeline->Next(i);
        if (!args.cache.empty()) to_cache.push_back(item.features);
      }
      RecordResult(detector, detector.Process(std::move(item.features), dataset.frame(i).timestamp_s, item.ms), &results);
      bar.Update(i + 1);
    }
    bar.Finish();
    if (!args.cache.empty() && !cached) SaveCachedFeatures(args.cache, feature_key, to_cache);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  RunOutputs outputs = WriteRunOutputs(args.out, config, dataset, results);
  WriteRunReport(args.out, config, outputs, results.size(), wall_s);
  PrintRunSummary(std::cout, config, dataset, results, outputs, wall_s);
  return kExitOk;
}

}  // namespace

void AddRunCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "Detect loops along a dataset and score them against the ground truth");
  run->add_option("--config", args->config, "YAML configuration (see config/)")->required()->check(CLI::ExistingFile);
  run->add_option("--dataset-root", args->dataset_root, "Overrides dataset.root");
  run->add_option("--sequence", args->sequence, "Overrides dataset.sequence (KITTI)");
  run->add_option("--vocab", args->vocabulary, "Overrides vocabulary.file");
  run->add_option("--set", args->sets, "Overrides any key: --set detector.alpha=0.4 (repeatable)");
  run->add_option("--out", args->out, "Output folder")->required();
  run->add_option("--cache", args->cache, "Cache folder for features and in-sequence vocabularies (reused across runs)");
  run->callback([action, args] { *action = [args] { return RunDetector(*args); }; });
}

}  // namespace loopdetect::cli
