// What `run`, `sweep` and `bench` share before the detector starts: the vocabulary.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/features.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect::cli {

// The run's vocabulary: vocabulary.file when set, else one trained on every train_step-th frame
// of the sequence (from `cached` features when given, else extracted), taken from `cache_dir`
// when an identical training was cached there. Null for an index that needs none (index.method
// hashbow, hbst): nothing is trained.
std::shared_ptr<const Vocabulary> RunVocabulary(const RunConfig& config, const Dataset& dataset, const std::string& cache_dir,
                                                const std::string& feature_key, const std::vector<Features>* cached);

// CheckDirectIndexLevel, LoadConfigVocabulary and MakeConfigIndex (the file-only part) are in the
// library's config module (loopdetect/config.h): the Python module builds its detector with them.

// Saves a vocabulary trained on the sequence (vocabulary.file empty) as OUT/vocabulary.ldv; does
// nothing for a vocabulary file. Called with the first output of a run, so that a run that fails
// earlier leaves the files of an earlier run in OUT as they were.
void SaveTrainedVocabulary(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary, const std::string& out_dir);

// A new, empty index of config.index (the vocabulary tree on `vocabulary`): MakeConfigIndex.
inline std::unique_ptr<PlaceIndex> MakeRunIndex(const RunConfig& config, const std::shared_ptr<const Vocabulary>& vocabulary) {
  return MakeConfigIndex(config, vocabulary);
}

}  // namespace loopdetect::cli
