// The configuration of `loopdetect benchmark`: a YAML file listing datasets, methods and
// features; the command runs every (dataset, features, method) cell.
//
//   datasets:
//     - {name: ukbench56, type: groups, images: DIR, groups: DIR/groups.tsv}
//     - {name: holidays, type: holidays, images: DIR}
//     - {name: ukbench, type: ukbench, images: DIR}
//     - {name: oxford5k, type: oxford, images: DIR, gt: DIR}          # paris: the same
//     - {name: kitti06, type: kitti, root: DIR, sequence: "06", radius_m: 4, min_gap_s: 10,
//        min_travel_m: 25, dislocal_s: 2, stride: 1, max_frames: 0}
//       # any of them: vocabulary: {file: F} or {k: 10, levels: 4, seed: 0, step: 1}
//   methods: [vocabulary_tree, hashbow, hbst,
//             {name: hashbow16x1, method: hashbow, set: [index.hashbow.bits=16, index.hashbow.num_tables=1]}]
//   features:
//     - {type: orb, num_features: 1000}      # name: defaults to the type
//     - {type: onnx, model: xfeat.onnx, input_width: 640, input_height: 480, layout: xfeat, clahe: false}
//   threads: 0                                # extraction and training; 0 = every core
//   max_k: 25                                 # recall@K curve up to K
//
// Relative paths are read relative to the configuration file's folder.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "loopdetect/ground_truth.h"
#include "loopdetect/retrieval_datasets.h"

namespace loopdetect::cli {

struct BenchmarkDataset {
  std::string name;
  std::string type;     // as written (checked when the dataset is read: a bad one is an error row)
  std::string images;   // groups, ukbench, holidays, oxford
  std::string groups;   // groups
  std::string gt;       // oxford
  std::string root;     // kitti
  std::string sequence = "00";
  GroundTruthOptions ground_truth;
  double dislocal_s = 2.0;
  int stride = 1;
  int max_frames = 0;
  std::string vocabulary_file;  // empty: train on the dataset's images
  int vocabulary_k = 10;
  int vocabulary_levels = 4;
  std::uint64_t vocabulary_seed = 0;
  int vocabulary_step = 1;  // train on every step-th image
  // Mini-batch k-means for the vocabularies of the DescriptorSet features (brisk, akaze, sift,
  // onnx): rows per batch, 0 = Lloyd's iterations; ORB's Descriptor256 tree trains with Lloyd.
  int vocabulary_mini_batch = 0;
  std::string vocabulary_scoring = "l1";  // scoring.h's names: l1, l2, chi-square, kl, bhattacharyya, dot-product
  int vocabulary_mini_batch_iterations = 100;
  int line = 0;             // of the configuration, for messages
};

// The benchmark's one method that is not an index.method: the vocabulary tree's bags of words
// ranked by a ball tree over the histograms (bow_ball_tree.h) instead of the inverted index.
inline constexpr const char* kBallTreeMethod = "ball_tree";

struct BenchmarkMethod {
  std::string name;    // column `method`
  std::string method;  // index.method, or ball_tree (the vocabulary tree's bags ranked by a BowBallTree)
  std::vector<std::string> sets;  // index.* "key=value"
};

struct BenchmarkFeatures {
  std::string name;  // column `features`
  std::string type;  // orb, brisk, akaze, sift, onnx
  int num_features = 1000;
  std::string model;        // onnx: the model file
  std::string layout = "auto";  // onnx: auto, xfeat, superpoint
  int input_width = 0;      // onnx: network input size, pixels (0 x 0: the image's, rounded to 32)
  int input_height = 0;
  bool clahe = false;       // CLAHE before detection (every type)
  bool equalize = false;    // global histogram equalisation before detection (when clahe is off)
};

struct BenchmarkConfig {
  std::vector<BenchmarkDataset> datasets;
  std::vector<BenchmarkMethod> methods;
  std::vector<BenchmarkFeatures> features;
  int threads = 0;
  int max_k = 25;
};

// ConfigError listing every problem (YAML syntax, unknown or missing keys, wrong types, unknown
// method names, duplicate names) with its line; IoError for a missing file.
BenchmarkConfig LoadBenchmarkConfig(const std::string& path);

}  // namespace loopdetect::cli
