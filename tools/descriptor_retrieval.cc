#include "tools/descriptor_retrieval.h"

#include <algorithm>

#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"

namespace loopdetect::cli {

using internal::MillisecondsSince;
using internal::SteadyClock;

DescriptorRetrievalFeatures ExtractDescriptorRetrievalFeatures(const RetrievalDataset& dataset, const DescriptorExtractorOptions& options,
                                                               int threads) {
  options.Check();
  DescriptorRetrievalFeatures f;
  f.images.resize(dataset.images.size());
  f.regions.resize(dataset.queries.size());
  // Loading a network per chunk would cost more than it saves: one chunk, one extractor.
  const bool onnx = options.type == FeatureType::kOnnx;
  const std::size_t jobs = dataset.images.size() + dataset.queries.size();
  f.region_ms = ForEachRetrievalImage(
      dataset, onnx ? 1 : internal::ResolveThreads(threads), onnx ? std::max<std::size_t>(jobs, 1) : 2,
      [&] {
        auto extractor = std::make_shared<const DescriptorExtractor>(options);
        return RetrievalExtraction{[&f, extractor](std::size_t i, const std::string& path) { f.images[i] = extractor->ExtractFromFile(path); },
                                   [&f, extractor](std::size_t q, const cv::Mat& crop) { f.regions[q] = extractor->Extract(crop); }};
      },
      &f.image_ms);
  return f;
}

RetrievalQueries RunDescriptorRetrievalQueries(const DescriptorVocabulary& vocabulary, const RetrievalDataset& dataset,
                                               const DescriptorRetrievalFeatures& features) {
  DescriptorDatabase database(vocabulary.scoring());
  return RankRetrievalQueries(
      dataset, [&](std::size_t i) { database.Add(vocabulary.Transform(features.images[i])); },
      [&](std::size_t q, std::size_t size, double* ms) {
        const RetrievalQuery& query = dataset.queries[q];
        const BowVector bow = vocabulary.Transform(query.has_region ? features.regions[q] : features.images[static_cast<std::size_t>(query.image)]);
        const auto start = SteadyClock::now();
        std::vector<QueryResult> results = database.Query(bow, static_cast<int>(size), static_cast<std::int64_t>(size) - 1);
        *ms = MillisecondsSince(start);
        return results;
      });
}

}  // namespace loopdetect::cli
