#include "tools/feature_pipeline.h"

#include <algorithm>

#include "loopdetect/core/timing.h"
#include "loopdetect/errors.h"

namespace loopdetect::cli {

FeaturePipeline::FeaturePipeline(const Dataset& dataset, const FeatureExtractorOptions& options, bool threaded, std::size_t first,
                                 std::size_t max_ahead)
    : dataset_(dataset), extractor_(options), threaded_(threaded), first_(first), max_ahead_(std::max<std::size_t>(max_ahead, 1)) {
  if (threaded_) worker_ = std::thread([this] { Produce(); });
}

FeaturePipeline::~FeaturePipeline() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

FeaturePipeline::Item FeaturePipeline::Next(std::size_t i) {
  if (!threaded_) return Extract(i);
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !queue_.empty() || error_; });
  if (queue_.empty()) std::rethrow_exception(error_);
  Item item = std::move(queue_.front());
  queue_.pop_front();
  changed_.notify_all();
  return item;
}

FeaturePipeline::Item FeaturePipeline::Extract(std::size_t i) {
  const auto start = internal::SteadyClock::now();
  Item item;
  const cv::Mat image = dataset_.LoadImage(i);
  try {
    item.features = extractor_.Extract(image);
  } catch (const InvalidArgumentError& e) {
    throw IoError(dataset_.frame(i).image_path + ": " + e.what());
  }
  item.ms = internal::MillisecondsSince(start);
  return item;
}

void FeaturePipeline::Produce() {
  try {
    for (std::size_t i = first_; i < dataset_.size(); ++i) {
      Item item = Extract(i);
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return queue_.size() < max_ahead_ || stop_; });
      if (stop_) return;
      queue_.push_back(std::move(item));
      changed_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
    changed_.notify_all();
  }
}

}  // namespace loopdetect::cli
