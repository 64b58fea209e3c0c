// loopdetect run: the main job. Replays a dataset through the detector and writes loops.csv,
// metrics.json (when the ground truth is known), timing.json, config.yaml and a summary.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "loopdetect/config.h"
#include "loopdetect/core/checksum.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/loop_detector.h"
#include "loopdetect/metrics.h"
#include "tools/commands.h"
#include "tools/common_run_options.h"
#include "tools/feature_cache.h"
#include "tools/feature_pipeline.h"
#include "tools/report.h"
#include "tools/run_command.h"
#include "tools/run_outputs.h"
#include "tools/run_setup.h"

namespace loopdetect::cli {
namespace {

struct RunArgs {
  CommonRunArguments common;
  RunRequest request;  // all but config and overrides (from `common`)
};

// config.yaml without its run: section (how a run goes, not what it computes: pipelined, threads).
std::string WithoutRunSection(const std::string& yaml) {
  std::istringstream in(yaml);
  std::string line, out;
  bool in_run = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != ' ') in_run = line == "run:";
    if (!in_run) out += line + "\n";
  }
  return out;
}

// A resumed run must compute what the interrupted one did: same configuration (OUT/config.yaml,
// written when it started) but for the run: section.
void CheckSameConfiguration(const std::string& saved_path, const std::string& current) {
  std::string saved;
  try {
    saved = internal::ReadFile(saved_path);
  } catch (const IoError&) {
    throw IoError(saved_path + ": missing; cannot tell which configuration made the checkpoint");
  }
  if (WithoutRunSection(saved) == WithoutRunSection(current)) return;
  std::istringstream a(WithoutRunSection(saved)), b(WithoutRunSection(current));
  // Both list every key in the same order (ConfigToYaml): compare line by line.
  std::string la, lb, differences, section;
  while (std::getline(a, la) && std::getline(b, lb)) {
    if (!la.empty() && la[0] != ' ') section = la.substr(0, la.size() - 1);
    if (la == lb) continue;
    const std::size_t ka = la.find(": "), kb = lb.find(": ");
    if (ka == std::string::npos || kb == std::string::npos) continue;
    differences += "\n  " + section + "." + la.substr(la.find_first_not_of(' '), ka - la.find_first_not_of(' ')) + " was " +
                   la.substr(ka + 2) + ", now " + lb.substr(kb + 2);
  }
  throw InvalidArgumentError("--resume: the configuration differs from the interrupted run's (" + saved_path + "):" +
                             (differences.empty() ? std::string(" different keys") : differences));
}

// The checkpoint of a resumed run must be of this dataset: frame count and times agree.
void CheckCheckpointMatchesDataset(const std::string& path, const LoopDetector& detector, const Dataset& dataset) {
  const std::size_t n = detector.num_frames();
  if (n > dataset.size())
    throw FormatError(path + ": holds " + std::to_string(n) + " frames, the dataset has " + std::to_string(dataset.size()));
  for (std::size_t i = 0; i < n; ++i) {
    const double t = detector.result(static_cast<FrameId>(i)).timestamp_s;
    if (t != dataset.frame(i).timestamp_s) {
      char buffer[160];
      std::snprintf(buffer, sizeof(buffer), ": frame %zu has time %.6f s there, %.6f s in the dataset", i, t,
                    dataset.frame(i).timestamp_s);
      throw FormatError(path + buffer + " (a checkpoint of another sequence)");
    }
  }
}

void SaveCheckpoint(const std::string& out, const std::string& config_yaml, const LoopDetector& detector,
                    const Dataset& dataset, const std::vector<DetectionResult>& results, bool compact) {
  // The configuration first: --resume checks that it continues the same one.
  internal::WriteFileAtomically(out + "/config.yaml", config_yaml);
  CheckpointOptions checkpoint;
  checkpoint.store_features = !compact;
  detector.Save(out + "/checkpoint.ldck", checkpoint);  // then: loops.csv is rebuilt from it on --resume
  WritePerFrameOutputs(out, dataset, results);
}

}  // namespace

RunResult RunSequence(const RunRequest& args, std::ostream* summary) {
  const RunConfig config = LoadRunConfig(args.config, args.overrides);
  PrepareOutputFolder(args.out);
  const std::string checkpoint = args.out + "/checkpoint.ldck";
  const std::string config_yaml = ConfigToYaml(config);
  if (args.resume) {
    if (!std::filesystem::exists(checkpoint))
      throw IoError(checkpoint + ": no checkpoint to resume from (a run with --checkpoint-every N writes one)");
    CheckSameConfiguration(args.out + "/config.yaml", config_yaml);
  }
  // OUT/config.yaml is written with the first checkpoint or the results: a run that fails before
  // (bad input) leaves the files of an earlier run in OUT as they were.
  const auto wall_start = internal::SteadyClock::now();

  const Dataset dataset = Dataset::Open(config.dataset);
  for (const std::string& w : dataset.warnings()) std::cerr << "warning: " << w << "\n";
  if (dataset.size() == 0) throw IoError(config.dataset.root + ": the dataset has no frames");
  std::cerr << "dataset: " << dataset.size() << " frames from " << config.dataset.root << "\n";

  const bool orb = config.feature_type == "orb";
  std::string feature_key;
  std::optional<std::vector<Features>> cached;
  if (!args.cache.empty() && !orb) {
    std::cerr << "warning: the feature cache holds ORB features: --cache is not used for features.type " << config.feature_type << "\n";
  } else if (!args.cache.empty()) {
    feature_key = FeatureCacheKey(dataset, config.features);
    cached = LoadCachedFeatures(args.cache, feature_key, dataset.size());
    std::cerr << "features: " << (cached ? "from the cache" : "not cached yet") << " (key " << feature_key << ")\n";
  }
  const std::string cache_dir = orb ? args.cache : std::string();
  std::shared_ptr<const Vocabulary> vocabulary;
  std::shared_ptr<const DescriptorVocabulary> descriptor_vocabulary;  // features.type other than orb
  const std::string trained = args.out + (orb ? "/vocabulary.ldv" : "/vocabulary.ldkv");
  bool vocabulary_saved = true;
  if (args.resume && config.index.method == IndexMethod::kVocabularyTree && config.vocabulary.file.empty() &&
      std::filesystem::exists(trained)) {
    // The interrupted run trained it (the checkpoint refuses any other vocabulary).
    std::cerr << "vocabulary: " << trained << ", trained by the interrupted run\n";
    if (orb) {
      vocabulary = std::make_shared<Vocabulary>(Vocabulary::Load(trained));
    } else {
      descriptor_vocabulary = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Load(trained));
    }
  } else if (orb) {
    vocabulary = RunVocabulary(config, dataset, cache_dir, feature_key, cached ? &*cached : nullptr);
    vocabulary_saved = false;
  } else {
    descriptor_vocabulary = RunDescriptorVocabulary(config, dataset);
    vocabulary_saved = !config.vocabulary.file.empty();
  }
  // With the first checkpoint (--resume needs it) or the results, not before.
  auto save_vocabulary = [&] {
    if (!vocabulary_saved) {
      if (orb) {
        SaveTrainedVocabulary(config, vocabulary, args.out);
      } else {
        descriptor_vocabulary->Save(trained);
        std::cerr << "vocabulary: saved to " << trained << "\n";
      }
    }
    vocabulary_saved = true;
  };
  auto make_index = [&] {
    return orb ? MakeRunIndex(config, vocabulary)
               : MakeConfigDescriptorIndex(config, descriptor_vocabulary, config.vocabulary.file.empty() ? trained : config.vocabulary.file);
  };

  std::optional<LoopDetector> detector;
  if (args.resume) {
    // A compact checkpoint has no features: the cache's, or extracted again from the images
    // (deterministic; Load checks each frame against the saved hash).
    const FrameExtractor extractor(RunExtraction(config));
    const FeatureSource features = [&](FrameId f) {
      return cached ? (*cached)[f] : extractor.Extract(dataset.LoadImage(f));
    };
    const auto start = std::chrono::steady_clock::now();
    detector.emplace(LoopDetector::Load(checkpoint, make_index(), config.detector, config.features, dataset.intrinsics(), features));
    std::cerr << "resume: checkpoint loaded in " << internal::SecondsSince(start) << " s\n";
    CheckCheckpointMatchesDataset(checkpoint, *detector, dataset);
    std::cerr << "resume: " << detector->num_frames() << " frames from " << checkpoint << ", continuing at frame "
              << detector->num_frames() << " of " << dataset.size() << "\n";
  } else {
    detector.emplace(make_index(), config.detector, config.features, dataset.intrinsics());
  }
  const std::size_t first = detector->num_frames();
  std::vector<DetectionResult> results;
  results.reserve(dataset.size());
  for (std::size_t i = 0; i < first; ++i) results.push_back(detector->result(static_cast<FrameId>(i)));
  {
    std::vector<Features> to_cache;
    const bool keep = !cache_dir.empty() && !cached && first == 0;
    DetectFrames(config, dataset, *detector, cached ? &*cached : nullptr, keep ? &to_cache : nullptr, &results,
                 [&](std::size_t i) {
                   if (args.checkpoint_every > 0 && (i + 1) % static_cast<std::size_t>(args.checkpoint_every) == 0 &&
                       i + 1 < dataset.size()) {
                     save_vocabulary();
                     SaveCheckpoint(args.out, config_yaml, *detector, dataset, results, args.compact_checkpoints);
                   }
                 });
    if (keep) SaveCachedFeatures(args.cache, feature_key, to_cache);
  }
  // An earlier run's checkpoint would pair with this run's config.yaml: --resume must not take it.
  if (!args.resume && args.checkpoint_every == 0) std::filesystem::remove(checkpoint);
  save_vocabulary();
  if (args.checkpoint_every > 0)  // complete: --resume has nothing left
    SaveCheckpoint(args.out, config_yaml, *detector, dataset, results, args.compact_checkpoints);
  const double wall_s = internal::SecondsSince(wall_start);

  RunOutputs outputs = WriteRunOutputs(args.out, config, dataset, results);
  WriteRunReport(args.out, config, outputs, results.size(), wall_s);
  if (summary) PrintRunSummary(*summary, config, dataset, results, outputs, wall_s);
  return {config, std::move(results), std::move(outputs), wall_s};
}

namespace {

int RunDetector(const RunArgs& args) {
  RunRequest request = args.request;
  request.config = args.common.config;
  request.overrides = CommonOverrides(args.common);
  RunSequence(request, &std::cout);
  return kExitOk;
}

}  // namespace

void AddRunCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "Detect loops along a dataset and score them against the ground truth");
  CommonRunOptionsHelp help;
  help.config = "YAML configuration (see config/)";
  help.sequence = "Overrides dataset.sequence (KITTI)";
  help.set = "Overrides any key: --set detector.alpha=0.4 (repeatable)";
  AddCommonRunOptions(*run, &args->common, help);
  run->add_option("--out", args->request.out, "Output folder")->required();
  run->add_option("--cache", args->request.cache, "Cache folder for features and in-sequence vocabularies (reused across runs)");
  run->add_option("--checkpoint-every", args->request.checkpoint_every,
                  "Every N frames save the detector to OUT/checkpoint.ldck and the partial loops.csv (atomically)")
      ->check(CLI::PositiveNumber);
  run->add_flag("--compact-checkpoints", args->request.compact_checkpoints,
                "Checkpoints without the frames' features (3.6x smaller on the demo); --resume extracts them again from "
                "the images (or reads the --cache) and checks them against the saved hashes");
  run->add_flag("--resume", args->request.resume,
                "Continue an interrupted run from OUT/checkpoint.ldck (same configuration; loops.csv as if never stopped)");
  run->callback([action, args] { *action = [args] { return RunDetector(*args); }; });
}

}  // namespace loopdetect::cli
