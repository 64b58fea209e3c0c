// What `run`, `sweep`, `bench` and `posegraph` share before the detector starts (the vocabulary)
// and, for `run` and `posegraph`, the replay of the frames through it.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/features.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect::cli {

// Creates the output folder and checks that files can be created in it, before any work: a run
// that cannot write its results fails at once, with the reason.
void PrepareOutputFolder(const std::string& out);

// The run's vocabulary: vocabulary.file when set, else one trained on every train_step-th frame
// of the sequence (from `cached` features when given, else extracted), taken from `cache_dir`
// when an identical training was cached there. Null for an index that needs none (index.method
// hashbow, hbst): nothing is trained.
std::shared_ptr<const Vocabulary> RunVocabulary(const RunConfig& config, const Dataset& dataset, const std::string& cache_dir,
                                                const std::string& feature_key, const std::vector<Features>* cached);

// The vocabulary for features.type other than orb: vocabulary.file (LDKV, see `vocab train
// --type`) or one trained on every train_step-th frame of the sequence with vocabulary.k, levels,
// seed, max_iterations, weighting and scoring (DescriptorVocabulary, Lloyd's k-means).
std::shared_ptr<const DescriptorVocabulary> RunDescriptorVocabulary(const RunConfig& config, const Dataset& dataset);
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

// Replays frames detector.num_frames() .. dataset.size()-1 through `detector` as `run` does:
// features from `cached` when given, else extracted (on a second thread with config.pipelined);
// each result appended to *results (RecordResult), then after_frame(i) (checkpoints; may be
// empty). The extracted features are appended to *extracted when it is given (for the cache).
void DetectFrames(const RunConfig& config, const Dataset& dataset, LoopDetector& detector, const std::vector<Features>* cached,
                  std::vector<Features>* extracted, std::vector<DetectionResult>* results,
                  const std::function<void(std::size_t)>& after_frame = {});

// A whole fresh run of `dataset` (no checkpoint): features from / into `cache_dir` (none when
// empty), the run's vocabulary (RunVocabulary; saved into out_dir by SaveTrainedVocabulary), a
// new detector, DetectFrames. Returns one result per frame.
std::vector<DetectionResult> DetectSequence(const RunConfig& config, const Dataset& dataset, const std::string& cache_dir,
                                            const std::string& out_dir);

}  // namespace loopdetect::cli
