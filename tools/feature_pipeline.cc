#include "tools/feature_pipeline.h"

#include <algorithm>

#include "loopdetect/core/timing.h"
#include "loopdetect/errors.h"

namespace loopdetect::cli {

ExtractionOptions RunExtraction(const RunConfig& config) {
  ExtractionOptions o(config.features);
  if (config.feature_type != "orb") o.other = ConfigDescriptorOptions(config);
  return o;
}

FrameExtractor::FrameExtractor(const ExtractionOptions& options) {
  if (options.other) {
    other_.emplace(*options.other);
  } else {
    orb_.emplace(options.orb);
  }
}

Features FrameExtractor::Extract(const cv::Mat& image) const {
  if (orb_) return orb_->Extract(image);
  return ToFeatures(other_->Extract(image));
}

FeaturePipeline::FeaturePipeline(const Dataset& dataset, const ExtractionOptions& options, bool threaded, std::size_t first,
                                 std::size_t max_ahead, int workers)
    : dataset_(dataset),
      options_(options),
      extractor_(options),
      threaded_(threaded),
      max_ahead_(std::max<std::size_t>(max_ahead, 1)),
      next_(first),
      consumed_(first) {
  if (!threaded_) return;
  // A video decodes in order (one capture, each seek costs a keyframe's decoding): one worker.
  const int n = dataset.options().type == DatasetType::kVideo ? 1 : std::max(workers, 1);
  for (int w = 0; w < n; ++w) workers_.emplace_back([this] { Work(); });
}

FeaturePipeline::~FeaturePipeline() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  for (std::thread& t : workers_) t.join();
}

FeaturePipeline::Item FeaturePipeline::Next(std::size_t i) {
  if (!threaded_) return Extract(extractor_, i);
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return ready_.count(i) > 0 || errors_.count(i) > 0; });
  if (const auto e = errors_.find(i); e != errors_.end()) std::rethrow_exception(e->second);
  Item item = std::move(ready_.at(i));
  ready_.erase(i);
  consumed_ = i + 1;
  changed_.notify_all();
  return item;
}

FeaturePipeline::Item FeaturePipeline::Extract(const FrameExtractor& extractor, std::size_t i) const {
  const auto start = internal::SteadyClock::now();
  Item item;
  const cv::Mat image = dataset_.LoadImage(i);
  try {
    item.features = extractor.Extract(image);
  } catch (const InvalidArgumentError& e) {
    throw IoError(dataset_.frame(i).image_path + ": " + e.what());
  }
  item.ms = internal::MillisecondsSince(start);
  return item;
}

void FeaturePipeline::Work() {
  const FrameExtractor extractor(options_);  // OpenCV's detectors are not shared between threads
  for (;;) {
    std::size_t i = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || next_ >= dataset_.size() || next_ < consumed_ + max_ahead_; });
      if (stop_ || next_ >= dataset_.size()) return;
      i = next_++;
    }
    try {
      Item item = Extract(extractor, i);
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(i, std::move(item));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      errors_.emplace(i, std::current_exception());
    }
    changed_.notify_all();
  }
}

}  // namespace loopdetect::cli
