// What `loopdetect retrieval` and `loopdetect benchmark` share: features of a retrieval
// dataset's images (and query regions), the vocabulary trained on them, the index of a method,
// and the queries of a dataset against it.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/config.h"
#include "loopdetect/descriptor.h"
#include "loopdetect/features.h"
#include "loopdetect/place_index.h"
#include "loopdetect/retrieval_datasets.h"
#include "loopdetect/vocabulary.h"

namespace cv {
class Mat;
}

namespace loopdetect::cli {

struct RetrievalFeatures {
  std::vector<std::vector<Descriptor256>> images;   // per image of the dataset
  std::vector<std::vector<Descriptor256>> regions;  // per query: its region's (empty without one)
  std::vector<double> image_ms;                     // per image: decoding + extraction, ms
  double region_ms = 0.0;                           // all query regions together, ms
  double mean_features = 0.0;                       // descriptors per image
};

// What one worker of ForEachRetrievalImage does with a database image (by index and path) and
// with a query's region (by query index, the crop of its image).
struct RetrievalExtraction {
  std::function<void(std::size_t image, const std::string& path)> image;
  std::function<void(std::size_t query, const cv::Mat& crop)> region;
};

// Calls `make_worker` once per chunk of `chunk` jobs on `workers` threads, and its callbacks for
// every database image and every query with a region (the region clipped to the image, since
// Oxford's real-valued boxes may overhang it by a fraction of a pixel; an empty clip is skipped),
// with a progress bar. Fills `image_ms` (per image, ms) and returns the regions' total ms.
double ForEachRetrievalImage(const RetrievalDataset& dataset, int workers, std::size_t chunk,
                             const std::function<RetrievalExtraction()>& make_worker, std::vector<double>* image_ms);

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

// The loop of RunRetrievalQueries for any index: `add(i)` adds image i (timed as add_ms),
// `query(q, size)` ranks query q's database of `size` images (timed as query_ms; it describes the
// query before it starts its own clock, or not at all).
RetrievalQueries RankRetrievalQueries(const RetrievalDataset& dataset, const std::function<void(std::size_t image)>& add,
                                      const std::function<std::vector<QueryResult>(std::size_t query, std::size_t size, double* ms)>& query);

// The queries ranked by a ball tree over the images' bags of words (bow_ball_tree.h: L2 over the
// L2-normalised histograms, every frame of the query's database, exact) instead of an inverted
// index. `image_bow(i)` / `query_bow(q)` give the bags (timed: each image's as its add_ms, and
// the tree's build is added to the last one); the tree holds the images up to the largest
// database.
RetrievalQueries RunBallTreeQueries(const RetrievalDataset& dataset, const std::function<BowVector(std::size_t image)>& image_bow,
                                    const std::function<BowVector(std::size_t query)>& query_bow);

}  // namespace loopdetect::cli
