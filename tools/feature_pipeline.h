// Feature extraction for a replayed dataset, optionally on a second thread that runs ahead of
// the detector (frame t+1 is extracted while frame t is queried and verified).
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "loopdetect/dataset.h"
#include "loopdetect/features.h"

namespace loopdetect::cli {

// Extracts features on a second thread, at most `max_ahead` frames ahead of the detector.
class FeaturePipeline {
 public:
  // Frames first, first + 1, ... (a resumed run starts after its checkpoint).
  FeaturePipeline(const Dataset& dataset, const FeatureExtractorOptions& options, bool threaded, std::size_t first = 0,
                  std::size_t max_ahead = 2);
  ~FeaturePipeline();
  struct Item {
    Features features;
    double ms = 0.0;
  };
  // Features of frame i (frames are requested in order first, first + 1, ...); rethrows the
  // worker's error.
  Item Next(std::size_t i);

 private:
  Item Extract(std::size_t i);
  void Produce();
  const Dataset& dataset_;
  const FeatureExtractor extractor_;
  const bool threaded_;
  const std::size_t first_;
  const std::size_t max_ahead_;
  std::thread worker_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Item> queue_;
  std::exception_ptr error_;
  bool stop_ = false;
};

}  // namespace loopdetect::cli
