#include "tools/retrieval_engine.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>

#include <opencv2/imgcodecs.hpp>

#include "loopdetect/bow_ball_tree.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/errors.h"
#include "loopdetect/features/image_file.h"
#include "tools/progress_bar.h"

namespace loopdetect::cli {

using internal::MillisecondsSince;
using internal::SteadyClock;

double ForEachRetrievalImage(const RetrievalDataset& dataset, int workers, std::size_t chunk,
                             const std::function<RetrievalExtraction()>& make_worker, std::vector<double>* image_ms) {
  const std::size_t n = dataset.images.size();
  std::vector<std::size_t> region_queries;
  for (std::size_t q = 0; q < dataset.queries.size(); ++q)
    if (dataset.queries[q].has_region) region_queries.push_back(q);
  image_ms->assign(n, 0.0);
  std::vector<double> region_ms(region_queries.size(), 0.0);
  const std::size_t jobs = n + region_queries.size();
  ProgressBar bar("features", jobs);
  std::atomic<std::size_t> done{0};
  internal::ParallelForChunks(jobs, workers, chunk, [&](std::size_t begin, std::size_t end) {
    const RetrievalExtraction worker = make_worker();
    for (std::size_t i = begin; i < end; ++i) {
      const auto start = SteadyClock::now();
      if (i < n) {
        worker.image(i, dataset.images[i]);
        (*image_ms)[i] = MillisecondsSince(start);
      } else {
        const std::size_t query = region_queries[i - n];
        const RetrievalQuery& q = dataset.queries[query];
        const std::string& path = dataset.images[static_cast<std::size_t>(q.image)];
        const cv::Mat image = internal::ReadImageFile(path, cv::IMREAD_GRAYSCALE, " (query " + q.name + ")");
        const int x1 = std::clamp(static_cast<int>(std::floor(q.region.x1)), 0, image.cols);
        const int y1 = std::clamp(static_cast<int>(std::floor(q.region.y1)), 0, image.rows);
        const int x2 = std::clamp(static_cast<int>(std::ceil(q.region.x2)), 0, image.cols);
        const int y2 = std::clamp(static_cast<int>(std::ceil(q.region.y2)), 0, image.rows);
        if (x2 > x1 && y2 > y1) worker.region(query, image(cv::Rect(x1, y1, x2 - x1, y2 - y1)).clone());
        region_ms[i - n] = MillisecondsSince(start);
      }
      bar.Update(++done);
    }
  });
  bar.Finish();
  return std::accumulate(region_ms.begin(), region_ms.end(), 0.0);
}

RetrievalFeatures ExtractRetrievalFeatures(const RetrievalDataset& dataset, const FeatureExtractorOptions& options, int threads) {
  options.Check();
  RetrievalFeatures f;
  f.images.resize(dataset.images.size());
  f.regions.resize(dataset.queries.size());
  f.region_ms = ForEachRetrievalImage(
      dataset, internal::ResolveThreads(threads), 2,
      [&] {
        auto extractor = std::make_shared<const FeatureExtractor>(options);
        return RetrievalExtraction{
            [&f, extractor](std::size_t i, const std::string& path) { f.images[i] = extractor->ExtractFromFile(path).descriptors; },
            [&f, extractor](std::size_t q, const cv::Mat& crop) { f.regions[q] = extractor->Extract(crop).descriptors; }};
      },
      &f.image_ms);
  std::size_t total = 0;
  for (const auto& d : f.images) total += d.size();
  f.mean_features = f.images.empty() ? 0.0 : static_cast<double>(total) / static_cast<double>(f.images.size());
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

RetrievalQueries RankRetrievalQueries(const RetrievalDataset& dataset, const std::function<void(std::size_t image)>& add,
                                      const std::function<std::vector<QueryResult>(std::size_t query, std::size_t size, double* ms)>& query) {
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
  std::size_t added = 0;
  for (std::size_t q : order) {
    const auto size = static_cast<std::size_t>(dataset.queries[q].database_size);
    for (; added < size; ++added) {
      const auto start = SteadyClock::now();
      add(added);
      out.add_ms.push_back(MillisecondsSince(start));
    }
    std::vector<QueryResult>& ranking = out.rankings[q];
    if (size > 0) ranking = query(q, size, &out.query_ms[q]);
    listed.assign(size, 0);
    for (const QueryResult& r : ranking) listed[r.frame] = 1;
    for (std::size_t i = 0; i < size; ++i)
      if (!listed[i]) ranking.push_back({static_cast<FrameId>(i), 0.0});
  }
  return out;
}

RetrievalQueries RunRetrievalQueries(PlaceIndex* index, const RetrievalDataset& dataset, const RetrievalFeatures& features) {
  return RankRetrievalQueries(
      dataset, [&](std::size_t i) { index->Add(index->Describe(features.images[i])); },
      [&](std::size_t q, std::size_t size, double* ms) {
        const RetrievalQuery& query = dataset.queries[q];
        const IndexedFrame described =
            index->Describe(query.has_region ? features.regions[q] : features.images[static_cast<std::size_t>(query.image)]);
        const auto start = SteadyClock::now();
        std::vector<QueryResult> results = index->Query(described, static_cast<int>(size), static_cast<std::int64_t>(size) - 1);
        *ms = MillisecondsSince(start);
        return results;
      });
}

RetrievalQueries RunBallTreeQueries(const RetrievalDataset& dataset, const std::function<BowVector(std::size_t image)>& image_bow,
                                    const std::function<BowVector(std::size_t query)>& query_bow) {
  std::size_t images = 0;
  for (const RetrievalQuery& q : dataset.queries) images = std::max(images, static_cast<std::size_t>(q.database_size));
  std::vector<BowVector> bows(images);
  std::vector<double> add_ms(images, 0.0);
  for (std::size_t i = 0; i < images; ++i) {
    const auto start = SteadyClock::now();
    bows[i] = image_bow(i);
    add_ms[i] = MillisecondsSince(start);
  }
  const auto build_start = SteadyClock::now();
  const BowBallTree tree(bows);
  if (!add_ms.empty()) add_ms.back() += MillisecondsSince(build_start);
  RetrievalQueries out = RankRetrievalQueries(
      dataset, [](std::size_t) {},
      [&](std::size_t q, std::size_t size, double* ms) {
        const BowVector bow = query_bow(q);
        const auto start = SteadyClock::now();
        std::vector<QueryResult> results = tree.Query(bow, static_cast<int>(size), static_cast<std::int64_t>(size) - 1);
        *ms = MillisecondsSince(start);
        return results;
      });
  out.add_ms = std::move(add_ms);
  return out;
}

}  // namespace loopdetect::cli
