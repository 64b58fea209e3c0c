// The YAML configuration of a run (`loopdetect run --config FILE`): every option of every stage,
// with DLoopDetector's defaults. Keys are "section.name" (e.g. detector.alpha); `--set
// section.name=value` overrides a key after the file is read.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/descriptor_set.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/features.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/place_index_options.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect {

// Every problem of a configuration at once, one per line of what().
class ConfigError : public FormatError {
 public:
  ConfigError(const std::string& source, std::vector<std::string> problems);
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

struct VocabularyConfig {
  // Vocabulary file (.ldv, ORBvoc .txt, DBoW2 .yml[.gz]); empty = train one on the sequence
  // itself first ("full indexing", as the seed evaluations did).
  std::string file;
  // Training of that in-sequence vocabulary.
  VocabularyTrainOptions train;
  // Train on every train_step-th frame (DLoopDetector baseline: 3).
  int train_step = 3;
};

struct RunConfig {
  // Also holds the odometry: section (dataset.simulate_odometry, dataset.odometry_simulation).
  DatasetOptions dataset;
  FeatureExtractorOptions features;
  // features.type (orb, brisk, akaze, sift, onnx) and features.model (the ONNX file): the online
  // detector extracts orb only today (checked); the other types run in `loopdetect benchmark`.
  std::string feature_type = "orb";
  std::string feature_model;
  VocabularyConfig vocabulary;
  // index.method vocabulary_tree needs vocabulary.file or trains one on the sequence first;
  // hashbow (random bits) and hbst run online: no training pass, no vocabulary.
  PlaceIndexOptions index;
  LoopDetectorOptions detector;
  GroundTruthOptions ground_truth;
  // External ground truth ("row col" pair list); empty = derive it from the poses.
  std::string ground_truth_pairs;
  // Extract frame t+1 on a second thread while frame t is queried and verified (same results).
  bool pipelined = true;
  // With `pipelined`: how many frames the extraction thread may run ahead of the detector, at
  // most (frames; about 56 KB each at 1000 ORB features). Deep enough to absorb a loop segment,
  // where the detector's pose work takes longer than extracting a frame for hundreds of frames
  // in a row while the frames between loops take far less. Never changes a result.
  int pipeline_frames = 256;
  // With `pipelined`: threads extracting frames side by side (each its own extractor; frames are
  // still handed to the detector in order; a video is read by one). With 2, extraction also uses
  // the core the detector leaves idle between loops. Never changes a result.
  int extraction_threads = 2;
};

// Reads `path` (YAML mapping of sections), then applies `overrides` ("key=value"), then checks
// every value. ConfigError listing every unknown key, wrong type and out-of-range value.
RunConfig LoadRunConfig(const std::string& path, const std::vector<std::string>& overrides = {});
// Defaults, then overrides (no file).
RunConfig MakeRunConfig(const std::vector<std::string>& overrides, const std::string& source = "--set");

// Applies "key=value" to `config`; ConfigError for an unknown key or a value of the wrong type.
void SetConfigValue(RunConfig* config, const std::string& key, const std::string& value, const std::string& source);
// Current value of a key as text (ConfigError for an unknown key).
std::string GetConfigValue(const RunConfig& config, const std::string& key);
// All keys in a fixed order.
std::vector<std::string> ConfigKeys();
// The whole configuration as YAML (every key, current values): written next to the results.
// Relative paths are written absolute (resolved against the working directory), so that
// LoadRunConfig of the text gives back the same configuration wherever the file is.
std::string ConfigToYaml(const RunConfig& config);
// InvalidArgument problems of every options struct, as ConfigError lines.
void CheckRunConfig(const RunConfig& config, const std::string& source);

// --- the detector of a configuration (what `loopdetect run` and the Python module build) -----

// ConfigError "<vocabulary_name>: ... detector.direct_index_levels_up ..." when the vocabulary has
// no level that many levels above its leaves (the database would refuse it without naming the key
// or the file).
void CheckDirectIndexLevel(const RunConfig& config, const Vocabulary& vocabulary, const std::string& vocabulary_name);

// The vocabulary of vocabulary.file (loaded, checked by CheckDirectIndexLevel); null for an index
// that needs none (index.method hashbow, hbst), whatever vocabulary.file says. A vocabulary tree
// with vocabulary.file empty needs one trained on the sequence first (the CLI does that):
// InvalidArgumentError naming vocabulary.file.
std::shared_ptr<const Vocabulary> LoadConfigVocabulary(const RunConfig& config);

// A new, empty index of config.index (the vocabulary tree on `vocabulary`, direct index at
// detector.direct_index_levels_up).
std::unique_ptr<PlaceIndex> MakeConfigIndex(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary);

// --- features other than ORB (features.type brisk, akaze, sift, onnx) -----------------------

// The DescriptorExtractor options of features.type / features.model with features.num_features
// and the CLAHE keys (the ORB-only keys do not apply).
DescriptorExtractorOptions ConfigDescriptorOptions(const RunConfig& config);
// InvalidArgumentError "<what>: features.type <type> ..." unless features.type is orb: for the
// commands that run the ORB path only.
void RequireOrbFeatures(const RunConfig& config, const std::string& what);
// The vocabulary tree over features.type's descriptors: `vocabulary` must be of that kind (for
// onnx, learned floats; their width is checked at the first frame) and index.method
// vocabulary_tree; ConfigError naming `vocabulary_name` otherwise, or when the tree has no level
// detector.direct_index_levels_up above its leaves.
std::unique_ptr<PlaceIndex> MakeConfigDescriptorIndex(const RunConfig& config, const std::shared_ptr<const DescriptorVocabulary>& vocabulary,
                                                      const std::string& vocabulary_name);

// A new detector of `config` (index, detector and feature options) on `vocabulary` (see
// LoadConfigVocabulary) with the camera's intrinsics (geometric verification estimates the pose
// only with them).
LoopDetector MakeConfigDetector(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary,
                                std::optional<CameraIntrinsics> intrinsics);

}  // namespace loopdetect
