// The detector of a RunConfig: what `loopdetect run` and the Python module both start from.
#include "loopdetect/config.h"

#include "loopdetect/errors.h"
#include "loopdetect/vocabulary_tree_index.h"

namespace loopdetect {

namespace {

void CheckDirectIndexLevel(const RunConfig& config, int vocabulary_levels, const std::string& vocabulary_name) {
  const int levels_up = config.detector.direct_index_levels_up;
  if (levels_up < vocabulary_levels) return;
  throw ConfigError(vocabulary_name, {"detector.direct_index_levels_up: " + std::to_string(levels_up) +
                                          " levels up does not fit this vocabulary of " + std::to_string(vocabulary_levels) +
                                          " levels (must be 0.." + std::to_string(vocabulary_levels - 1) + ")"});
}

}  // namespace

void CheckDirectIndexLevel(const RunConfig& config, const Vocabulary& vocabulary, const std::string& vocabulary_name) {
  CheckDirectIndexLevel(config, vocabulary.levels(), vocabulary_name);
}

std::shared_ptr<const Vocabulary> LoadConfigVocabulary(const RunConfig& config) {
  if (config.index.method != IndexMethod::kVocabularyTree) return nullptr;
  if (config.vocabulary.file.empty())
    throw InvalidArgumentError(
        "vocabulary.file is empty: index.method vocabulary_tree needs a vocabulary (a file, or one trained on the "
        "sequence first as `loopdetect run` does)");
  auto vocabulary = std::make_shared<Vocabulary>(Vocabulary::Load(config.vocabulary.file));
  CheckDirectIndexLevel(config, *vocabulary, config.vocabulary.file);
  return vocabulary;
}

std::unique_ptr<PlaceIndex> MakeConfigIndex(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary) {
  return MakePlaceIndex(config.index, vocabulary, config.detector.direct_index_levels_up);
}

LoopDetector MakeConfigDetector(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary,
                                std::optional<CameraIntrinsics> intrinsics) {
  return LoopDetector(MakeConfigIndex(config, vocabulary), config.detector, config.features, intrinsics);
}

DescriptorExtractorOptions ConfigDescriptorOptions(const RunConfig& config) {
  DescriptorExtractorOptions o;
  o.type = ParseFeatureType(config.feature_type);
  o.num_features = config.features.num_features;
  o.clahe = config.features.clahe;
  o.clahe_clip_limit = config.features.clahe_clip_limit;
  o.clahe_tiles = config.features.clahe_tiles;
  o.orb = config.features;
  o.model = config.feature_model;
  return o;
}

void RequireOrbFeatures(const RunConfig& config, const std::string& what) {
  if (config.feature_type != "orb")
    throw InvalidArgumentError(what + ": features.type " + config.feature_type +
                               " is not supported here (it runs the 256-bit ORB path only; `loopdetect run` and `loopdetect benchmark` take every type)");
}

std::unique_ptr<PlaceIndex> MakeConfigDescriptorIndex(const RunConfig& config, const std::shared_ptr<const DescriptorVocabulary>& vocabulary,
                                                      const std::string& vocabulary_name) {
  if (config.index.method != IndexMethod::kVocabularyTree)
    throw ConfigError(vocabulary_name, {"index.method: " + ToString(config.index.method) + " indexes 256-bit ORB descriptors; features.type " +
                                            config.feature_type + " needs vocabulary_tree"});
  const DescriptorKind expected = KindOf(ParseFeatureType(config.feature_type));
  if (vocabulary->kind() != expected)
    throw ConfigError(vocabulary_name, {"features.type: the vocabulary is for " + DescribeKind(vocabulary->kind(), vocabulary->width()) +
                                            " descriptors, but " + config.feature_type + " gives " + ToString(expected) + " descriptors"});
  CheckDirectIndexLevel(config, vocabulary->levels(), vocabulary_name);
  return std::make_unique<DescriptorTreeIndex>(vocabulary, config.detector.direct_index_levels_up);
}

}  // namespace loopdetect
