// What `loopdetect retrieval` and `loopdetect benchmark` share: features of a retrieval
// dataset's images (and query regions), the vocabulary trained on them, the index of a method,
// and the queries of a dataset against it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/descriptor.h"
#include "loopdetect/features.h"
#include "loopdetect/place_index.h"
#include "loopdetect/retrieval_datasets.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect::cli {

struct RetrievalFeatures {
  std::vector<std::vector<Descriptor256>> images;   // per image of the dataset
  std::vector<std::vector<Descriptor256>> regions;  // per query: its region's (empty without one)
  std::vector<double> image_ms;                     // per image: decoding + extraction, ms
  double region_ms = 0.0;                           // all query regions together, ms
  double mean_features = 0.0;                       // descriptors per image
};

// ORB features of every image on `threads` threads (0 = all cores), with a progress bar; a
// query with a region is extracted again from its crop (the region clipped to the image), so
// that it gets the full feature budget. IoError naming a bad image.
RetrievalFeatures ExtractRetrievalFeatures(const RetrievalDataset& dataset, const FeatureExtractorOptions& options, int threads);

// A vocabulary trained on `descriptors` (the benchmark's own images), with a progress bar.
std::shared_ptr<const Vocabulary> TrainRetrievalVocabulary(const std::vector<std::vector<Descriptor256>>& descriptors,
                                                          const VocabularyTrainOptions& options);

// The run configuration of one method: index.method = `method`, no direct index above the words
// (retrieval verifies nothing), then the index.* keys of `sets` ("key=value"). ConfigError for a
// bad key or value; InvalidArgumentError for a key outside index.*, naming `source`.
RunConfig RetrievalIndexConfig(const std::string& method, const std::vector<std::string>& sets, const std::string& source);

struct RetrievalQueries {
  // Per query of the dataset: every image of its database, best first: the index's results, then
  // the images sharing nothing with the query in id order.
  std::vector<std::vector<QueryResult>> rankings;
  std::vector<double> add_ms;    // per added image: describe + add, ms
  std::vector<double> query_ms;  // per query: the index query alone (described first), ms
};

// Adds the images to `index` in order and runs every query once its database (images 0 ..
// database_size - 1) is in: all images first for a photo benchmark; along the sequence, each
// frame querying the frames older than its dislocal window. Images beyond the largest database
// are never added.
RetrievalQueries RunRetrievalQueries(PlaceIndex* index, const RetrievalDataset& dataset, const RetrievalFeatures& features);

}  // namespace loopdetect::cli
