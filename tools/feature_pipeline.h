// Feature extraction for a replayed dataset, optionally on worker threads that run ahead of the
// detector (frames t+1, t+2, ... are extracted while frame t is queried and verified).
#pragma once

#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include <optional>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/descriptor_set.h"
#include "loopdetect/features.h"

namespace loopdetect::cli {

// What a run extracts: ORB by the Descriptor256 FeatureExtractor, or another features.type by
// DescriptorExtractor (`other` set).
struct ExtractionOptions {
  ExtractionOptions(const FeatureExtractorOptions& orb_options) : orb(orb_options) {}  // NOLINT: ORB, as before
  FeatureExtractorOptions orb;
  std::optional<DescriptorExtractorOptions> other;
};
ExtractionOptions RunExtraction(const RunConfig& config);

// One thread's extractor of ExtractionOptions: the detector's Features of an image.
class FrameExtractor {
 public:
  explicit FrameExtractor(const ExtractionOptions& options);
  Features Extract(const cv::Mat& image) const;

 private:
  std::optional<FeatureExtractor> orb_;
  std::optional<DescriptorExtractor> other_;
};

// Extracts features on `workers` threads (each with its own extractor), at most `max_ahead`
// frames ahead of the detector; frames are handed out in order whatever order they finish in.
class FeaturePipeline {
 public:
  // Frames first, first + 1, ... (a resumed run starts after its checkpoint).
  FeaturePipeline(const Dataset& dataset, const ExtractionOptions& options, bool threaded, std::size_t first = 0,
                  std::size_t max_ahead = 2, int workers = 1);
  ~FeaturePipeline();
  struct Item {
    Features features;
    double ms = 0.0;
  };
  // Features of frame i (frames are requested in order first, first + 1, ...); rethrows the
  // error of extracting frame i.
  Item Next(std::size_t i);

 private:
  Item Extract(const FrameExtractor& extractor, std::size_t i) const;
  void Work();
  const Dataset& dataset_;
  const ExtractionOptions options_;
  const FrameExtractor extractor_;  // the unthreaded path's
  const bool threaded_;
  const std::size_t max_ahead_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::size_t next_;      // the next frame a worker takes
  std::size_t consumed_;  // the next frame Next hands out
  std::map<std::size_t, Item> ready_;
  std::map<std::size_t, std::exception_ptr> errors_;
  bool stop_ = false;
};

}  // namespace loopdetect::cli
