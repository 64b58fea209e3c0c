// loopdetect retrieval: image retrieval through the bag-of-words database on a benchmark whose
// images come in groups (UKBench): every image is added, then every image queries all of them.
#include <algorithm>
#include <atomic>
#include <filesystem>
#include <iostream>
#include <set>

#include "loopdetect/core/file_util.h"
#include "loopdetect/core/parallel.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/config.h"
#include "loopdetect/database.h"
#include "loopdetect/errors.h"
#include "loopdetect/features.h"
#include "loopdetect/image_groups.h"
#include "loopdetect/retrieval_metrics.h"
#include "loopdetect/vocabulary.h"
#include "tools/commands.h"
#include "tools/image_list.h"
#include "tools/progress_bar.h"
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

// Image paths of the groups file's rows; IoError naming the file and the row for a missing one.
// Images of the folder that the groups file does not list are reported on stderr, not used.
std::vector<std::string> ResolveImages(const std::string& folder, const std::string& groups_file,
                                       const std::vector<ImageGroup>& groups) {
  namespace fs = std::filesystem;
  std::set<std::string> listed;
  std::vector<std::string> paths;
  for (const ImageGroup& g : groups) {
    const std::string path = (fs::path(folder) / g.image).string();
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
      throw IoError(path + ": no such image (listed on " + groups_file + ":" + std::to_string(g.line) + ")");
    }
    paths.push_back(path);
    listed.insert(fs::path(path).filename().string());
  }
  int unlisted = 0;
  for (const std::string& image : ListImages(folder)) unlisted += !listed.count(fs::path(image).filename().string());
  if (unlisted > 0) {
    std::cerr << "warning: " << unlisted << " images of " << folder << " are not in " << groups_file << "; not used\n";
  }
  return paths;
}

std::shared_ptr<const Vocabulary> GetVocabulary(const RetrievalArgs& args, const std::vector<std::vector<Descriptor256>>& descriptors,
                                                RetrievalRun* run) {
  if (!args.vocabulary.empty()) {
    auto vocabulary = std::make_shared<const Vocabulary>(Vocabulary::Load(args.vocabulary));
    run->vocabulary = args.vocabulary;
    return vocabulary;
  }
  VocabularyTrainOptions options;
  options.branching = args.branching;
  options.levels = args.levels;
  options.seed = args.seed;
  options.num_threads = args.threads;
  options.Check();
  std::cerr << "no --vocab given: training a k=" << options.branching << " L=" << options.levels << " vocabulary on the "
            << descriptors.size() << " images themselves (seed " << options.seed << ")\n";
  std::size_t total = 0;
  for (const auto& d : descriptors) total += d.size();
  ProgressBar bar("k-means ", total * static_cast<std::size_t>(options.levels));
  auto vocabulary = std::make_shared<const Vocabulary>(
      Vocabulary::Train(descriptors, options, [&](std::size_t done, std::size_t) { bar.Update(done); }));
  bar.Finish();
  run->vocabulary = "trained on the images (k=" + std::to_string(options.branching) + ", L=" + std::to_string(options.levels) +
                    ", seed " + std::to_string(options.seed) + ")";
  return vocabulary;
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
  const std::vector<ImageGroup> groups = ReadImageGroups(args.groups);
  const std::vector<std::string> paths = ResolveImages(args.images, args.groups, groups);
  for (const ImageGroup& g : groups) {
    run.images.push_back(g.image);
    run.groups.push_back(g.group);
  }
  const std::size_t n = paths.size();

  // Features, on all threads.
  std::vector<std::vector<Descriptor256>> descriptors(n);
  std::vector<double> feature_ms(n);
  {
    ProgressBar bar("features", n);
    std::atomic<std::size_t> done{0};
    internal::ParallelForChunks(n, internal::ResolveThreads(args.threads), 2, [&](std::size_t begin, std::size_t end) {
      const FeatureExtractor extractor(feature_options);
      for (std::size_t i = begin; i < end; ++i) {
        const auto start = SteadyClock::now();
        descriptors[i] = extractor.ExtractFromFile(paths[i]).descriptors;
        feature_ms[i] = MillisecondsSince(start);
        bar.Update(++done);
      }
    });
    bar.Finish();
  }
  std::size_t total = 0;
  for (const auto& d : descriptors) total += d.size();
  run.mean_features = n == 0 ? 0.0 : static_cast<double>(total) / static_cast<double>(n);
  run.features_ms = Median(feature_ms);

  // The index: --method, its keys from --set index.*=... (the run configuration's).
  std::vector<std::string> overrides{"index.method=" + args.method, "detector.direct_index_levels_up=0"};
  for (const std::string& s : args.sets) {
    if (s.rfind("index.", 0) != 0) throw InvalidArgumentError("--set " + s + ": retrieval takes index.* keys only");
    overrides.push_back(s);
  }
  RunConfig config;  // only index.* keys are read: the rest (dataset, ...) stays unchecked
  for (const std::string& o : overrides) {
    const std::size_t eq = o.find('=');
    if (eq == std::string::npos) throw InvalidArgumentError("--set " + o + ": expected key=value");
    SetConfigValue(&config, o.substr(0, eq), o.substr(eq + 1), "--set");
  }
  std::shared_ptr<const Vocabulary> vocabulary;
  if (config.index.method == IndexMethod::kVocabularyTree) {
    vocabulary = GetVocabulary(args, descriptors, &run);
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

  // Add every image, then let every image query all of them (as described once all are added).
  std::vector<double> add_ms(n), query_ms(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto start = SteadyClock::now();
    index->Add(index->Describe(descriptors[i]));
    add_ms[i] = MillisecondsSince(start);
  }
  run.rankings.resize(n);
  std::vector<std::vector<int>> ranked_ids(n);
  std::vector<char> listed(n);
  for (std::size_t q = 0; q < n; ++q) {
    const IndexedFrame query = index->Describe(descriptors[q]);  // "query" times the index query alone
    const auto start = SteadyClock::now();
    const std::vector<QueryResult> results = index->Query(query, static_cast<int>(n), static_cast<std::int64_t>(n) - 1);
    query_ms[q] = MillisecondsSince(start);
    run.self_first += !results.empty() && results.front().frame == q;
    std::vector<QueryResult>& ranking = run.rankings[q];
    std::fill(listed.begin(), listed.end(), 0);
    listed[q] = 1;
    for (const QueryResult& r : results) {
      if (r.frame == q) continue;
      ranking.push_back(r);
      listed[r.frame] = 1;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!listed[i]) ranking.push_back({static_cast<FrameId>(i), 0.0});
    }
    for (const QueryResult& r : ranking) ranked_ids[q].push_back(static_cast<int>(r.frame));
  }
  run.add_ms = Median(add_ms);
  run.query_ms = Median(query_ms);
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
