// loopdetect retrieval: image retrieval through the bag-of-words database on a benchmark whose
// images come in groups (UKBench): every image is added, then every image queries all of them.
#include <algorithm>
#include <filesystem>
#include <iostream>

#include "loopdetect/core/file_util.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/config.h"
#include "loopdetect/database.h"
#include "loopdetect/errors.h"
#include "loopdetect/features.h"
#include "loopdetect/image_groups.h"
#include "loopdetect/retrieval_datasets.h"
#include "loopdetect/retrieval_metrics.h"
#include "loopdetect/vocabulary.h"
#include "tools/commands.h"
#include "tools/retrieval_engine.h"
#include "tools/retrieval_outputs.h"
#include "tools/run_setup.h"

namespace loopdetect::cli {
namespace {

struct RetrievalArgs {
  std::string images;
  std::string groups;
  std::string vocabulary;
  int num_features = 1000;
  int branching = 10;
  int levels = 4;
  std::uint64_t seed = 0;
  int threads = 0;
  int ranking_depth = 0;
  std::string out;
  std::string method = "vocabulary_tree";
  std::vector<std::string> sets;  // index.* keys of the configuration
};

using internal::MillisecondsSince;
using internal::SteadyClock;

// The median proper (of an even count, the mean of the two middle ones), unlike
// internal::UpperMedian of the benchmarks.
double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

int RunRetrieval(const RetrievalArgs& args) {
  const auto wall_start = SteadyClock::now();
  FeatureExtractorOptions feature_options;
  feature_options.num_features = args.num_features;
  feature_options.Check();
  if (args.ranking_depth < 0) throw InvalidArgumentError("--ranking-depth must be >= 0 (0 = every image)");

  RetrievalRun run;
  run.images_dir = args.images;
  run.groups_file = args.groups;
  run.num_features = args.num_features;
  const RetrievalDataset dataset = ReadGroupsRetrieval(args.images, args.groups);
  for (const std::string& w : dataset.warnings) std::cerr << "warning: " << w << "\n";
  run.images = dataset.names;
  run.groups = dataset.groups;
  const std::size_t n = dataset.images.size();

  const RetrievalFeatures features = ExtractRetrievalFeatures(dataset, feature_options, args.threads);
  run.mean_features = features.mean_features;
  run.features_ms = Median(features.image_ms);

  // The index: --method, its keys from --set index.*=... (the run configuration's).
  const RunConfig config = RetrievalIndexConfig(args.method, args.sets, "--set");
  std::shared_ptr<const Vocabulary> vocabulary;
  if (config.index.method == IndexMethod::kVocabularyTree) {
    if (!args.vocabulary.empty()) {
      vocabulary = std::make_shared<const Vocabulary>(Vocabulary::Load(args.vocabulary));
      run.vocabulary = args.vocabulary;
    } else {
      VocabularyTrainOptions options;
      options.branching = args.branching;
      options.levels = args.levels;
      options.seed = args.seed;
      options.num_threads = args.threads;
      options.Check();
      std::cerr << "no --vocab given: training a k=" << options.branching << " L=" << options.levels << " vocabulary on the "
                << n << " images themselves (seed " << options.seed << ")\n";
      vocabulary = TrainRetrievalVocabulary(features.images, options);
      run.vocabulary = "trained on the images (k=" + std::to_string(options.branching) + ", L=" + std::to_string(options.levels) +
                       ", seed " + std::to_string(options.seed) + ")";
    }
    run.branching = vocabulary->branching();
    run.levels = vocabulary->levels();
    run.words = vocabulary->num_words();
  } else if (!args.vocabulary.empty()) {
    throw InvalidArgumentError("--vocab is for --method vocabulary_tree (" + ToString(config.index.method) + " needs none)");
  } else {
    run.vocabulary = "none (online method)";
  }
  std::unique_ptr<PlaceIndex> index = MakeRunIndex(config, vocabulary);
  run.method = ToString(config.index.method);
  run.index = index->Description();

  // Add every image, then let every image query all of them (as described once all are added);
  // the query itself leaves the ranking (N-S counts it as rank 1).
  RetrievalQueries queries = RunRetrievalQueries(index.get(), dataset, features);
  run.rankings.resize(n);
  std::vector<std::vector<int>> ranked_ids(n);
  for (std::size_t q = 0; q < n; ++q) {
    const std::vector<QueryResult>& all = queries.rankings[q];
    run.self_first += !all.empty() && all.front().score > 0.0 && all.front().frame == q;
    for (const QueryResult& r : all) {
      if (r.frame == q) continue;
      run.rankings[q].push_back(r);
      ranked_ids[q].push_back(static_cast<int>(r.frame));
    }
  }
  run.add_ms = Median(queries.add_ms);
  run.query_ms = Median(queries.query_ms);
  run.scores = ScoreRankings(ranked_ids, run.groups);
  run.wall_s = internal::SecondsSince(wall_start);

  PrintRetrievalSummary(std::cout, run);
  if (!args.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.out, ec);
    if (ec) throw IoError(args.out + ": cannot create the output folder: " + ec.message());
    internal::WriteFileAtomically(args.out + "/retrieval.json", RetrievalJson(run));
    internal::WriteFileAtomically(args.out + "/ranking.csv", RankingCsv(run, args.ranking_depth));
    std::cout << "wrote " << args.out << "/retrieval.json, " << args.out << "/ranking.csv\n";
  }
  return kExitOk;
}

}  // namespace

void AddRetrievalCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<RetrievalArgs>();
  CLI::App* retrieval = app.add_subcommand(
      "retrieval", "Image retrieval benchmark (UKBench style): every image queries all others through the database");
  retrieval->add_option("--images", args->images, "Folder of the benchmark's images")->required();
  retrieval->add_option("--gt", args->groups, "Groups file: header, then 'image<TAB>group' per line (groups.tsv)")->required();
  retrieval->add_option("--method", args->method, "Place index: vocabulary_tree, hashbow or hbst")->capture_default_str();
  retrieval->add_option("--set", args->sets, "An index.* key of the configuration, e.g. --set index.hashbow.bits=12 (repeatable)");
  retrieval->add_option("--vocab", args->vocabulary, "Vocabulary file (vocabulary_tree; default: train one on the images themselves)");
  retrieval->add_option("--features", args->num_features, "ORB features per image")->capture_default_str();
  retrieval->add_option("--k", args->branching, "Branching factor of a trained vocabulary")->capture_default_str();
  retrieval->add_option("--levels,-L", args->levels, "Depth of a trained vocabulary")->capture_default_str();
  retrieval->add_option("--seed", args->seed, "Seed of the vocabulary training")->capture_default_str();
  retrieval->add_option("--threads", args->threads, "Worker threads (0 = all cores)")->capture_default_str();
  retrieval->add_option("--ranking-depth", args->ranking_depth, "Rows per query in ranking.csv (0 = every image)")
      ->capture_default_str();
  retrieval->add_option("--out", args->out, "Folder for retrieval.json and ranking.csv");
  retrieval->callback([action, args] { *action = [args] { return RunRetrieval(*args); }; });
}

}  // namespace loopdetect::cli
