#include "tools/descriptor_retrieval.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>

#include <opencv2/imgcodecs.hpp>

#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/features/image_file.h"
#include "tools/progress_bar.h"

namespace loopdetect::cli {

using internal::MillisecondsSince;
using internal::SteadyClock;

DescriptorRetrievalFeatures ExtractDescriptorRetrievalFeatures(const RetrievalDataset& dataset, const DescriptorExtractorOptions& options,
                                                               int threads) {
  options.Check();
  const std::size_t n = dataset.images.size();
  std::vector<std::size_t> region_queries;
  for (std::size_t q = 0; q < dataset.queries.size(); ++q)
    if (dataset.queries[q].has_region) region_queries.push_back(q);
  DescriptorRetrievalFeatures f;
  f.images.resize(n);
  f.image_ms.resize(n);
  f.regions.resize(dataset.queries.size());
  std::vector<double> region_ms(region_queries.size(), 0.0);
  const std::size_t jobs = n + region_queries.size();
  ProgressBar bar("features", jobs);
  std::atomic<std::size_t> done{0};
  const bool onnx = options.type == FeatureType::kOnnx;
  // Loading a network per chunk would cost more than it saves: one chunk, one extractor.
  const int workers = onnx ? 1 : internal::ResolveThreads(threads);
  internal::ParallelForChunks(jobs, workers, onnx ? jobs : 2, [&](std::size_t begin, std::size_t end) {
    const DescriptorExtractor extractor(options);
    for (std::size_t i = begin; i < end; ++i) {
      const auto start = SteadyClock::now();
      if (i < n) {
        f.images[i] = extractor.ExtractFromFile(dataset.images[i]);
        f.image_ms[i] = MillisecondsSince(start);
      } else {
        const RetrievalQuery& q = dataset.queries[region_queries[i - n]];
        const std::string& path = dataset.images[static_cast<std::size_t>(q.image)];
        const cv::Mat image = internal::ReadImageFile(path, cv::IMREAD_GRAYSCALE, " (query " + q.name + ")");
        const int x1 = std::clamp(static_cast<int>(std::floor(q.region.x1)), 0, image.cols);
        const int y1 = std::clamp(static_cast<int>(std::floor(q.region.y1)), 0, image.rows);
        const int x2 = std::clamp(static_cast<int>(std::ceil(q.region.x2)), 0, image.cols);
        const int y2 = std::clamp(static_cast<int>(std::ceil(q.region.y2)), 0, image.rows);
        if (x2 > x1 && y2 > y1) f.regions[region_queries[i - n]] = extractor.Extract(image(cv::Rect(x1, y1, x2 - x1, y2 - y1)).clone());
        region_ms[i - n] = MillisecondsSince(start);
      }
      bar.Update(++done);
    }
  });
  bar.Finish();
  f.region_ms = std::accumulate(region_ms.begin(), region_ms.end(), 0.0);
  return f;
}

RetrievalQueries RunDescriptorRetrievalQueries(const DescriptorVocabulary& vocabulary, const RetrievalDataset& dataset,
                                               const DescriptorRetrievalFeatures& features) {
  const std::size_t num_queries = dataset.queries.size();
  std::vector<std::size_t> order(num_queries);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return dataset.queries[a].database_size < dataset.queries[b].database_size;
  });
  DescriptorDatabase database(vocabulary.scoring());
  RetrievalQueries out;
  out.rankings.resize(num_queries);
  out.query_ms.resize(num_queries);
  std::vector<char> listed;
  for (std::size_t q : order) {
    const RetrievalQuery& query = dataset.queries[q];
    const auto size = static_cast<std::size_t>(query.database_size);
    while (database.size() < size) {
      const auto start = SteadyClock::now();
      database.Add(vocabulary.Transform(features.images[database.size()]));
      out.add_ms.push_back(MillisecondsSince(start));
    }
    const BowVector bow = vocabulary.Transform(query.has_region ? features.regions[q] : features.images[static_cast<std::size_t>(query.image)]);
    const auto start = SteadyClock::now();
    const std::vector<QueryResult> results =
        size == 0 ? std::vector<QueryResult>{} : database.Query(bow, static_cast<int>(size), static_cast<std::int64_t>(size) - 1);
    out.query_ms[q] = MillisecondsSince(start);
    std::vector<QueryResult>& ranking = out.rankings[q];
    ranking = results;
    listed.assign(size, 0);
    for (const QueryResult& r : results) listed[r.frame] = 1;
    for (std::size_t i = 0; i < size; ++i)
      if (!listed[i]) ranking.push_back({static_cast<FrameId>(i), 0.0});
  }
  return out;
}

}  // namespace loopdetect::cli
