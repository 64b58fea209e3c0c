// The work of `loopdetect sweep` as functions, so that the CLI and the Python module
// (loopdetect.sweep, loopdetect.SweepSequence) run the same code. The threshold-independent work
// of a sequence (features, vocabulary, the replay cache of bags of words, queries and
// verifications) is a SweepSequence, made once; each setting is then one Replay() of it, which
// is what a distributed sweep schedules per (sequence, setting).
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "loopdetect/pr_curve.h"

namespace loopdetect::cli {

struct SweepParam {
  std::string key;
  std::vector<std::string> values;
};

// "key=a:b:step" (inclusive numeric range) or "key=v1,v2,..."; keys of detector.*,
// verification.*, ground_truth.* only. InvalidArgumentError otherwise.
SweepParam ParseSweepParam(const std::string& text);

// Cartesian product of the parameters' values, the first parameter varying slowest.
std::vector<std::vector<std::string>> SweepGrid(const std::vector<SweepParam>& params);

// One sequence's threshold-independent work, shared by every setting replayed on it.
class SweepSequence {
 public:
  // Opens base.dataset (warnings to stderr), takes its features from `cache_dir` (empty: none)
  // or extracts them, and its vocabulary as `loopdetect run` does (RunVocabulary). IoError for a
  // dataset without frames.
  SweepSequence(const RunConfig& base, const std::string& cache_dir);

  // ConfigError / InvalidArgumentError when `setting` cannot replay this sequence (another
  // index.method, a direct-index level the vocabulary does not have).
  void CheckSetting(const RunConfig& setting) const;
  // The detector's result for every frame with `setting` (its features, dataset and vocabulary
  // keys must be those of the base). Thread-safe: settings may replay concurrently, sharing the
  // replay cache; with parallel_settings > 1 each setting's verification threads are capped to
  // its share of the cores (same results for any thread count).
  // `frame_done` (optional) is called after each frame (progress).
  std::vector<DetectionResult> Replay(const RunConfig& setting, int parallel_settings = 1,
                                      const std::function<void()>& frame_done = {}) const;
  // Replay() scored against the setting's ground truth (IoError when the dataset has none);
  // `ground_truth_source` (optional) says where it came from.
  DetectionMetrics Evaluate(const RunConfig& setting, std::string* ground_truth_source = nullptr) const;

  const RunConfig& base() const { return base_; }
  const Dataset& dataset() const { return dataset_; }
  const std::shared_ptr<const Vocabulary>& vocabulary() const { return vocabulary_; }
  ReplayCacheStats replay_stats() const { return GetReplayCacheStats(*replay_); }

 private:
  RunConfig base_;
  Dataset dataset_;
  std::vector<Features> features_;
  std::shared_ptr<const Vocabulary> vocabulary_;
  std::shared_ptr<ReplayCache> replay_;
};

struct SweepRequest {
  std::string config;                  // YAML configuration file (the base of every setting)
  std::vector<std::string> overrides;  // "key=value" for every setting (CommonOverrides)
  std::vector<std::string> params;     // "key=start:stop:step" or "key=v1,v2,..." (a grid)
  std::string cache;                   // feature / vocabulary cache folder; empty = none
  std::string out;                     // output folder; empty = write no files
  int threads = 0;                     // settings replayed in parallel; 0 = all cores
};

struct SweepResult {
  std::vector<SweepParam> params;
  std::vector<std::vector<std::string>> grid;  // per setting, the value of each parameter
  std::vector<PrPoint> points;                 // per setting: "key=value ..." and its metrics
  PrSummary summary;
  std::string ground_truth;  // the last setting's ground-truth source (summary.json)
  double seconds = 0.0;
  ReplayCacheStats replay;
};

// A setting's name in pr.csv's plot, summary.json and report.md: "key=value key2=value2".
std::string SweepSettingText(const std::vector<SweepParam>& params, const std::vector<std::string>& values);

// Writes pr.csv, summary.json, pr.png, config.yaml and report.md of `result` (params, grid,
// points, summary, ground_truth, seconds, replay) into `out`: all RunSweepJob writes but the
// sequence's own files (WriteSweepSequenceFiles). A distributed sweep that gathers the same
// points calls it too, so that its files are the local sweep's bytes.
void WriteSweepTables(const std::string& out, const RunConfig& base, const SweepResult& result);

// The setting RunSweepJob draws on trajectory.png: the best recall at 100% precision, else the
// best F1 (-1 for an empty sweep).
int SweepShownSetting(const PrSummary& summary);

// trajectory.png of setting `setting_text` (its detector `results` and ground truth) and the
// vocabulary trained on the sequence, if any (SaveTrainedVocabulary), into `out`.
void WriteSweepSequenceFiles(const std::string& out, const SweepSequence& sequence, const std::string& setting_text,
                             const std::vector<DetectionResult>& results, const std::optional<GroundTruth>& truth);

// Runs the grid and, when request.out is set, writes pr.csv, summary.json, pr.png,
// trajectory.png, config.yaml and report.md into it; with `summary` also prints the summary there.
SweepResult RunSweepJob(const SweepRequest& request, std::ostream* summary);

}  // namespace loopdetect::cli
