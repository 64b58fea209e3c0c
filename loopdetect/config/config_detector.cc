// The detector of a RunConfig: what `loopdetect run` and the Python module both start from.
#include "loopdetect/config.h"

namespace loopdetect {

void CheckDirectIndexLevel(const RunConfig& config, const Vocabulary& vocabulary, const std::string& vocabulary_name) {
  const int levels_up = config.detector.direct_index_levels_up;
  if (levels_up < vocabulary.levels()) return;
  throw ConfigError(vocabulary_name, {"detector.direct_index_levels_up: " + std::to_string(levels_up) +
                                          " levels up does not fit this vocabulary of " + std::to_string(vocabulary.levels()) +
                                          " levels (must be 0.." + std::to_string(vocabulary.levels() - 1) + ")"});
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

}  // namespace loopdetect
