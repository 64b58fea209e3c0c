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
#include "tools/run_outputs.h"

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


std::shared_ptr<const Vocabulary> TrainOnSequence(const RunConfig& config, const Dataset& dataset,
                                                  const std::vector<Features>* cached) {
  std::vector<std::size_t> frames;
  for (std::size_t i = 0; i < dataset.size(); i += static_cast<std::size_t>(config.vocabulary.train_step)) frames.push_back(i);
  std::cerr << "no vocabulary file given: training a k=" << config.vocabulary.train.branching
            << " L=" << config.vocabulary.train.levels << " vocabulary on " << frames.size()
            << " frames of the sequence itself (every " << config.vocabulary.train_step << ")\n";
  std::vector<std::vector<Descriptor256>> descriptors(frames.size());
  if (cached) {
    for (std::size_t i = 0; i < frames.size(); ++i) descriptors[i] = (*cached)[frames[i]].descriptors;
  } else {
    ProgressBar bar("vocab features", frames.size());
    std::atomic<std::size_t> done{0};
    internal::ParallelForChunks(frames.size(), internal::ResolveThreads(config.vocabulary.train.num_threads), 4,
                                [&](std::size_t begin, std::size_t end) {
                                  const FeatureExtractor extractor(config.features);
                                  for (std::size_t i = begin; i < end; ++i) {
                                    descriptors[i] = extractor.Extract(dataset.LoadImage(frames[i])).descriptors;
                                    bar.Update(++done);
                                  }
                                });
  }
  std::size_t total = 0;
  for (const auto& d : descriptors) total += d.size();
  ProgressBar bar("vocab k-means", total * static_cast<std::size_t>(config.vocabulary.train.levels));
  auto vocabulary = std::make_shared<Vocabulary>(
      Vocabulary::Train(descriptors, config.vocabulary.train, [&](std::size_t done, std::size_t) { bar.Update(done); }));
  bar.Finish();
  return vocabulary;
}

// The run's vocabulary: the configured file, else one trained on the sequence (taken from the
// cache when an identical training was cached). A trained one is saved as OUT/vocabulary.ldv.
std::shared_ptr<const Vocabulary> RunVocabulary(const RunConfig& config, const Dataset& dataset, const RunArgs& args,
                                                const std::string& feature_key, const std::vector<Features>* cached) {
  if (!config.vocabulary.file.empty()) return std::make_shared<Vocabulary>(Vocabulary::Load(config.vocabulary.file));
  std::string cache_path;
  if (!args.cache.empty()) {
    const std::string training = feature_key + GetConfigValue(config, "vocabulary.k") + GetConfigValue(config, "vocabulary.levels") +
                                 GetConfigValue(config, "vocabulary.weighting") + GetConfigValue(config, "vocabulary.scoring") +
                                 GetConfigValue(config, "vocabulary.seed") + GetConfigValue(config, "vocabulary.train_step") +
                                 GetConfigValue(config, "vocabulary.max_iterations");
    char key[17];
    std::snprintf(key, sizeof(key), "%016llx", static_cast<unsigned long long>(internal::Hash64(training.data(), training.size())));
    std::filesystem::create_directories(args.cache);
    cache_path = args.cache + "/vocabulary_" + key + ".ldv";
  }
  std::shared_ptr<const Vocabulary> vocabulary;
  if (!cache_path.empty() && std::filesystem::exists(cache_path)) {
    std::cerr << "vocabulary: trained on this sequence, from the cache " << cache_path << "\n";
    vocabulary = std::make_shared<Vocabulary>(Vocabulary::Load(cache_path));
  } else {
    vocabulary = TrainOnSequence(config, dataset, cached);
    if (!cache_path.empty()) vocabulary->Save(cache_path);
  }
  vocabulary->Save(args.out + "/vocabulary.ldv");
  std::cerr << "vocabulary: " << vocabulary->num_words() << " words, saved to " << args.out << "/vocabulary.ldv\n";
  return vocabulary;
}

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
      RunVocabulary(config, dataset, args, feature_key, cached ? &*cached : nullptr);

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
      results.push_back(detector.Process(std::move(item.features), dataset.frame(i).timestamp_s, item.ms));
      // detector.confirm_window: this frame settles the previous frame's pending loop.
      if (i > 0 && results[i - 1].status == DetectionStatus::kPendingConfirmation) results[i - 1].status = detector.result(i - 1).status;
      bar.Update(i + 1);
    }
    bar.Finish();
    if (!args.cache.empty() && !cached) SaveCachedFeatures(args.cache, feature_key, to_cache);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  RunOutputs outputs = WriteRunOutputs(args.out, config, dataset, results);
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
