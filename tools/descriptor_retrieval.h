// The retrieval benchmark's path for features other than ORB's Descriptor256 (BRISK, AKAZE,
// SIFT, ONNX): DescriptorSets of a dataset's images, a DescriptorVocabulary trained on them and
// a DescriptorDatabase (inverted index) queried like the vocabulary_tree method.
#pragma once

#include <vector>

#include "loopdetect/descriptor_set.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/retrieval_datasets.h"
#include "tools/retrieval_engine.h"

namespace loopdetect::cli {

struct DescriptorRetrievalFeatures {
  std::vector<DescriptorSet> images;   // per image of the dataset
  std::vector<DescriptorSet> regions;  // per query: its region's (empty without one)
  std::vector<double> image_ms;        // per image: decoding + extraction, ms
  double region_ms = 0.0;              // all query regions together, ms
};

// Features of every image (and query region, from its crop) on `threads` threads (0 = all
// cores); an ONNX network runs on one extractor (OpenCV's DNN threads itself). IoError naming a bad
// image.
DescriptorRetrievalFeatures ExtractDescriptorRetrievalFeatures(const RetrievalDataset& dataset, const DescriptorExtractorOptions& options,
                                                               int threads);

// As RunRetrievalQueries, with the vocabulary's bags of words in a DescriptorDatabase.
RetrievalQueries RunDescriptorRetrievalQueries(const DescriptorVocabulary& vocabulary, const RetrievalDataset& dataset,
                                               const DescriptorRetrievalFeatures& features);

}  // namespace loopdetect::cli
