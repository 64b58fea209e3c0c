#include "tools/retrieval_engine.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>

#include <opencv2/imgcodecs.hpp>

#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/image_file.h"
#include "tools/progress_bar.h"

namespace loopdetect::cli {

using internal::MillisecondsSince;
using internal::SteadyClock;

RetrievalFeatures ExtractRetrievalFeatures(const RetrievalDataset& dataset, const FeatureExtractorOptions& options, int threads) {
  options.Check();
  const std::size_t n = dataset.images.size();
  std::vector<std::size_t> region_queries;
  for (std::size_t q = 0; q < dataset.queries.size(); ++q)
    if (dataset.queries[q].has_region) region_queries.push_back(q);
  RetrievalFeatures f;
  f.images.resize(n);
  f.image_ms.resize(n);
  f.regions.resize(dataset.queries.size());
  std::vector<double> region_ms(region_queries.size(), 0.0);
  const std::size_t jobs = n + region_queries.size();
  ProgressBar bar("features", jobs);
  std::atomic<std::size_t> done{0};
  internal::ParallelForChunks(jobs, internal::ResolveThreads(threads), 2, [&](std::size_t begin, std::size_t end) {
    const FeatureExtractor extractor(options);
    for (std::size_t i = begin; i < end; ++i) {
      const auto start = SteadyClock::now();
      if (i < n) {
        f.images[i] = extractor.ExtractFromFile(dataset.images[i]).descriptors;
        f.image_ms[i] = MillisecondsSince(start);
      } else {
        const RetrievalQuery& q = dataset.queries[region_queries[i - n]];
        const std::string& path = dataset.images[static_cast<std::size_t>(q.image)];
        const cv::Mat image = internal::ReadImageFile(path, cv::IMREAD_GRAYSCALE, " (query " + q.name + ")");
        // Oxford's boxes are real-valued and may overhang the image by a fraction of a pixel.
        const int x1 = std::clamp(static_cast<int>(std::floor(q.region.x1)), 0, image.cols);
        const int y1 = std::clamp(static_cast<int>(std::floor(q.region.y1)), 0, image.rows);
        const int x2 = std::clamp(static_cast<int>(std::ceil(q.region.x2)), 0, image.cols);
        const int y2 = std::clamp(static_cast<int>(std::ceil(q.region.y2)), 0, image.rows);
        if (x2 > x1 && y2 > y1) f.regions[region_queries[i - n]] = extractor.Extract(image(cv::Rect(x1, y1, x2 - x1, y2 - y1)).clone()).descriptors;
        region_ms[i - n] = MillisecondsSince(start);
      }
      bar.Update(++done);
    }
  });
  bar.Finish();
  std::size_t total = 0;
  for (const auto& d : f.images) total += d.size();
  f.mean_features = n == 0 ? 0.0 : static_cast<double>(total) / static_cast<double>(n);
  f.region_ms = std::accumulate(region_ms.begin(), region_ms.end(), 0.0);
  return f;
}

std::shared_ptr<const Vocabulary> TrainRetrievalVocabulary(const std::vector<std::vector<Descriptor256>>& descriptors,
                                                          const VocabularyTrainOptions& options) {
  options.Check();
  std::size_t total = 0;
  for (const auto& d : descriptors) total += d.size();
  ProgressBar bar("k-means ", total * static_cast<std::size_t>(options.levels));
  auto vocabulary = std::make_shared<const Vocabulary>(
      Vocabulary::Train(descriptors, options, [&](std::size_t done, std::size_t) { bar.Update(done); }));
  bar.Finish();
  return vocabulary;
}

RunConfig RetrievalIndexConfig(const std::string& method, const std::vector<std::string>& sets, const std::string& source) {
  std::vector<std::string> overrides{"index.method=" + method, "detector.direct_index_levels_up=0"};
  for (const std::string& s : sets) {
    if (s.rfind("index.", 0) != 0) throw InvalidArgumentError(source + " " + s + ": retrieval takes index.* keys only");
    overrides.push_back(s);
  }
  RunConfig config;  // only index.* keys are read: the rest (dataset, ...) stays unchecked
  for (const std::string& o : overrides) {
    const std::size_t eq = o.find('=');
    if (eq == std::string::npos) throw InvalidArgumentError(source + " " + o + ": expected key=value");
    SetConfigValue(&config, o.substr(0, eq), o.substr(eq + 1), source);
  }
  return config;
}

RetrievalQueries RunRetrievalQueries(PlaceIndex* index, const RetrievalDataset& dataset, const RetrievalFeatures& features) {
  const std::size_t num_queries = dataset.queries.size();
  std::vector<std::size_t> order(num_queries);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return dataset.queries[a].database_size < dataset.queries[b].database_size;
  });
  RetrievalQueries out;
  out.rankings.resize(num_queries);
  out.query_ms.resize(num_queries);
  std::vector<char> listed;
  for (std::size_t q : order) {
    const RetrievalQuery& query = dataset.queries[q];
    const auto database = static_cast<std::size_t>(query.database_size);
    while (index->size() < database) {
      const auto start = SteadyClock::now();
      index->Add(index->Describe(features.images[index->size()]));
      out.add_ms.push_back(MillisecondsSince(start));
    }
    const IndexedFrame described =
        index->Describe(query.has_region ? features.regions[q] : features.images[static_cast<std::size_t>(query.image)]);
    const auto start = SteadyClock::now();
    const std::vector<QueryResult> results =
        database == 0 ? std::vector<QueryResult>{} : index->Query(described, static_cast<int>(database), static_cast<std::int64_t>(database) - 1);
    out.query_ms[q] = MillisecondsSince(start);
    std::vector<QueryResult>& ranking = out.rankings[q];
    ranking = results;
    listed.assign(database, 0);
    for (const QueryResult& r : results) listed[r.frame] = 1;
    for (std::size_t i = 0; i < database; ++i)
      if (!listed[i]) ranking.push_back({static_cast<FrameId>(i), 0.0});
  }
  return out;
}

}  // namespace loopdetect::cli
