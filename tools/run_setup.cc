#include "tools/run_setup.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "loopdetect/config.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/errors.h"
#include "loopdetect/vocabulary_tree_index.h"
#include "tools/feature_cache.h"
#include "tools/feature_pipeline.h"
#include "tools/progress_bar.h"
#include "tools/run_outputs.h"

namespace loopdetect::cli {
namespace {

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
  if (total == 0)  // bad data, not bad arguments: exit 1
    throw Error("cannot train a vocabulary on " + config.dataset.root + ": its frames have no features (blank images?)");
  ProgressBar bar("vocab k-means", total * static_cast<std::size_t>(config.vocabulary.train.levels));
  auto vocabulary = std::make_shared<Vocabulary>(
      Vocabulary::Train(descriptors, config.vocabulary.train, [&](std::size_t done, std::size_t) { bar.Update(done); }));
  bar.Finish();
  return vocabulary;
}

}  // namespace

std::shared_ptr<const DescriptorVocabulary> RunDescriptorVocabulary(const RunConfig& config, const Dataset& dataset) {
  if (!config.vocabulary.file.empty()) {
    auto vocabulary = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Load(config.vocabulary.file));
    std::cerr << "vocabulary: " << vocabulary->Description() << " from " << config.vocabulary.file << "\n";
    return vocabulary;
  }
  std::vector<std::size_t> frames;
  for (std::size_t i = 0; i < dataset.size(); i += static_cast<std::size_t>(config.vocabulary.train_step)) frames.push_back(i);
  std::cerr << "no vocabulary file given: training a k=" << config.vocabulary.train.branching << " L=" << config.vocabulary.train.levels
            << " " << config.feature_type << " vocabulary on " << frames.size() << " frames of the sequence itself (every "
            << config.vocabulary.train_step << ")\n";
  std::vector<DescriptorSet> sets(frames.size());
  ProgressBar bar("vocab features", frames.size());
  std::atomic<std::size_t> done{0};
  const DescriptorExtractorOptions options = ConfigDescriptorOptions(config);
  // ONNX networks run their own threads in OpenCV's DNN: one extractor then.
  const int threads = options.type == FeatureType::kOnnx ? 1 : internal::ResolveThreads(config.vocabulary.train.num_threads);
  internal::ParallelForChunks(frames.size(), threads, 4, [&](std::size_t begin, std::size_t end) {
    const DescriptorExtractor extractor(options);
    for (std::size_t i = begin; i < end; ++i) {
      sets[i] = extractor.Extract(dataset.LoadImage(frames[i]));
      bar.Update(++done);
    }
  });
  bar.Finish();
  std::size_t total = 0;
  for (const DescriptorSet& d : sets) total += d.size();
  if (total == 0) throw Error("cannot train a vocabulary on " + config.dataset.root + ": its frames have no features (blank images?)");
  DescriptorVocabularyOptions train;
  train.branching = config.vocabulary.train.branching;
  train.levels = config.vocabulary.train.levels;
  train.seed = config.vocabulary.train.seed;
  train.max_iterations = config.vocabulary.train.max_iterations;
  train.weighting = config.vocabulary.train.weighting;
  train.scoring = config.vocabulary.train.scoring;
  auto vocabulary = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Train(sets, train));
  std::cerr << "vocabulary: " << vocabulary->Description() << "\n";
  return vocabulary;
}

void PrepareOutputFolder(const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw IoError(out + ": cannot create the output folder: " + ec.message());
  if (!std::filesystem::is_directory(out, ec)) throw IoError(out + ": the output folder is not a folder");
  const std::string probe = out + "/.loopdetect_write_test." + std::to_string(::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError(out + ": cannot write into the output folder: " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

std::shared_ptr<const Vocabulary> RunVocabulary(const RunConfig& config, const Dataset& dataset, const std::string& cache_dir,
                                                const std::string& feature_key, const std::vector<Features>* cached) {
  if (config.index.method != IndexMethod::kVocabularyTree) {
    if (!config.vocabulary.file.empty())
      std::cerr << "warning: vocabulary.file " << config.vocabulary.file << " is not used by index.method "
                << ToString(config.index.method) << "\n";
    return nullptr;
  }
  if (!config.vocabulary.file.empty()) return LoadConfigVocabulary(config);
  std::string cache_path;
  if (!cache_dir.empty()) {
    const std::string training = feature_key + GetConfigValue(config, "vocabulary.k") + GetConfigValue(config, "vocabulary.levels") +
                                 GetConfigValue(config, "vocabulary.weighting") + GetConfigValue(config, "vocabulary.scoring") +
                                 GetConfigValue(config, "vocabulary.seed") + GetConfigValue(config, "vocabulary.train_step") +
                                 GetConfigValue(config, "vocabulary.max_iterations");
    char key[17];
    std::snprintf(key, sizeof(key), "%016llx", static_cast<unsigned long long>(internal::Hash64(training.data(), training.size())));
    std::filesystem::create_directories(cache_dir);
    cache_path = cache_dir + "/vocabulary_" + key + ".ldv";
  }
  std::shared_ptr<const Vocabulary> vocabulary;
  if (!cache_path.empty() && std::filesystem::exists(cache_path)) {
    std::cerr << "vocabulary: trained on this sequence, from the cache " << cache_path << "\n";
    vocabulary = std::make_shared<Vocabulary>(Vocabulary::Load(cache_path));
  } else {
    vocabulary = TrainOnSequence(config, dataset, cached);
    if (!cache_path.empty()) vocabulary->Save(cache_path);
  }
  std::cerr << "vocabulary: " << vocabulary->num_words() << " words\n";
  return vocabulary;
}

void SaveTrainedVocabulary(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary, const std::string& out_dir) {
  if (!config.vocabulary.file.empty() || !vocabulary) return;
  vocabulary->Save(out_dir + "/vocabulary.ldv");
  std::cerr << "vocabulary: saved to " << out_dir << "/vocabulary.ldv\n";
}

void DetectFrames(const RunConfig& config, const Dataset& dataset, LoopDetector& detector, const std::vector<Features>* cached,
                  std::vector<Features>* extracted, std::vector<DetectionResult>* results,
                  const std::function<void(std::size_t)>& after_frame) {
  const std::size_t first = detector.num_frames();
  std::optional<FeaturePipeline> pipeline;
  if (!cached) pipeline.emplace(dataset, RunExtraction(config), config.pipelined, first, config.pipeline_frames, config.extraction_threads);
  ProgressBar bar("detect", dataset.size());
  for (std::size_t i = first; i < dataset.size(); ++i) {
    FeaturePipeline::Item item;
    if (cached) {
      item.features = (*cached)[i];
    } else {
      item = pipeline->Next(i);
      if (extracted) extracted->push_back(item.features);
    }
    RecordResult(detector, detector.Process(std::move(item.features), dataset.frame(i).timestamp_s, FrameOdometry(dataset.frame(i)), item.ms),
                 results);
    bar.Update(i + 1);
    if (after_frame) after_frame(i);
  }
  bar.Finish();
}

std::vector<DetectionResult> DetectSequence(const RunConfig& config, const Dataset& dataset, const std::string& cache_dir,
                                            const std::string& out_dir) {
  RequireOrbFeatures(config, "this command");
  std::string feature_key;
  std::optional<std::vector<Features>> cached;
  if (!cache_dir.empty()) {
    feature_key = FeatureCacheKey(dataset, config.features);
    cached = LoadCachedFeatures(cache_dir, feature_key, dataset.size());
    std::cerr << "features: " << (cached ? "from the cache" : "not cached yet") << " (key " << feature_key << ")\n";
  }
  const std::shared_ptr<const Vocabulary> vocabulary =
      RunVocabulary(config, dataset, cache_dir, feature_key, cached ? &*cached : nullptr);
  LoopDetector detector(MakeRunIndex(config, vocabulary), config.detector, config.features, dataset.intrinsics());
  std::vector<DetectionResult> results;
  results.reserve(dataset.size());
  std::vector<Features> to_cache;
  const bool keep = !cache_dir.empty() && !cached;
  DetectFrames(config, dataset, detector, cached ? &*cached : nullptr, keep ? &to_cache : nullptr, &results);
  if (keep) SaveCachedFeatures(cache_dir, feature_key, to_cache);
  SaveTrainedVocabulary(config, vocabulary, out_dir);
  return results;
}

}  // namespace loopdetect::cli
