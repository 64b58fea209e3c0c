// loopdetect bench: timings of the vocabulary stages, each beside a baseline measured in the
// same run (medians of several repeats; read the ratios, the machines are noisy).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "loopdetect/core/file_util.h"
#include "loopdetect/core/random.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "tools/bench_baselines.h"
#include "tools/bench_detector.h"
#include "tools/bench_float_vocab.h"
#include "tools/bench_index.h"
#include "tools/bench_soak.h"
#include "tools/commands.h"

namespace loopdetect::cli {
namespace {

struct BenchArgs {
  int repeats = 5;
  int levels = 6;
  int train_descriptors = 300000;
  int train_levels = 5;
  bool skip_training = false;
  std::string out;
  std::string scratch = "";
};

double MedianMs(int repeats, const std::function<void()>& body) {
  std::vector<double> times;
  for (int r = 0; r < repeats; ++r) {
    const auto start = internal::SteadyClock::now();
    body();
    times.push_back(internal::MillisecondsSince(start));
  }
  return internal::UpperMedian(std::move(times));
}

struct Row {
  std::string name;
  double ours_ms;
  std::string baseline_name;
  double baseline_ms;
};

// Descriptors near random leaves (about 20 of 256 bits flipped), like real ORB descriptors that
// fall into a trained vocabulary's words.
std::vector<Descriptor256> QueryDescriptors(const Vocabulary& v, std::size_t count, std::uint64_t seed) {
  internal::Random rng(seed);
  std::vector<Descriptor256> out;
  for (std::size_t i = 0; i < count; ++i) {
    Descriptor256 d = v.node_descriptor(v.node_of_word(static_cast<WordId>(rng.Below(v.num_words()))));
    for (int f = 0; f < 20; ++f) {
      const int bit = static_cast<int>(rng.Below(256));
      d.words[bit >> 6] ^= std::uint64_t{1} << (bit & 63);
    }
    out.push_back(d);
  }
  return out;
}

std::vector<std::vector<Descriptor256>> TrainingSet(std::size_t total, std::uint64_t seed) {
  internal::Random rng(seed);
  std::vector<Descriptor256> prototypes(20000);
  for (auto& p : prototypes)
    for (auto& w : p.words) w = rng.Next();
  std::vector<std::vector<Descriptor256>> images(total / 1000);
  for (auto& image : images) {
    for (int i = 0; i < 1000; ++i) {
      Descriptor256 d = prototypes[rng.Below(prototypes.size())];
      for (int f = 0; f < 30; ++f) {
        const int bit = static_cast<int>(rng.Below(256));
        d.words[bit >> 6] ^= std::uint64_t{1} << (bit & 63);
      }
      image.push_back(d);
    }
  }
  return images;
}

int RunBench(const BenchArgs& args) {
  namespace fs = std::filesystem;
  const std::string scratch = args.scratch.empty() ? (fs::temp_directory_path() / "loopdetect_bench").string() : args.scratch;
  fs::create_directories(scratch);
  std::vector<Row> rows;
  std::ostringstream json;
  json << "{\n";

  std::cerr << "bench: building a k=10, L=" << args.levels << " vocabulary\n";
  const Vocabulary vocabulary = internal::MakeSyntheticVocabulary(10, args.levels, 1);
  const auto queries = QueryDescriptors(vocabulary, 1000, 2);
  {
    const bench::PointerTreeVocabulary pointer_tree(vocabulary);
    BowVector bow;
    const double ours = MedianMs(args.repeats * 20, [&] { bow = vocabulary.Transform(queries); });
    BowVector bow_di;
    FeatureVector fv;
    const double ours_di = MedianMs(args.repeats * 20, [&] { vocabulary.Transform(queries, 2, &bow_di, &fv); });
    std::map<WordId, double> baseline_bow;
    const double baseline = MedianMs(args.repeats * 20, [&] { baseline_bow = pointer_tree.Transform(queries); });
    if (baseline_bow.size() != bow.size()) std::cerr << "bench: warning: baseline and ours disagree on the words\n";
    rows.push_back({"transform 1000 descriptors (bag of words)", ours, "pointer tree (DBoW2 layout)", baseline});
    rows.push_back({"transform 1000 descriptors (+ direct index)", ours_di, "pointer tree (DBoW2 layout)", baseline});
  }
  const std::string ldv = scratch + "/bench.ldv";
  const std::string txt = scratch + "/bench_orbvoc.txt";
  vocabulary.Save(ldv);
  {
    const double ours = MedianMs(args.repeats, [&] { Vocabulary::Load(ldv); });
    const double floor = MedianMs(args.repeats, [&] { bench::ReadAllBytes(ldv); });
    rows.push_back({"load .ldv (" + std::to_string(fs::file_size(ldv) >> 20) + " MiB)", ours, "read the bytes only", floor});
  }
  {
    double export_ms = MedianMs(1, [&] { vocabulary.Save(txt); });
    const double ours = MedianMs(std::max(1, args.repeats / 2), [&] { Vocabulary::Load(txt); });
    const double baseline = MedianMs(1, [&] { bench::ParseOrbVocWithStreams(txt); });
    rows.push_back({"import ORBvoc.txt (" + std::to_string(fs::file_size(txt) >> 20) + " MiB)", ours, "getline + stringstream (DBoW2 way)", baseline});
    rows.push_back({"export ORBvoc.txt", export_ms, "-", 0.0});
  }
  if (!args.skip_training) {
    std::cerr << "bench: training k=10, L=" << args.train_levels << " on " << args.train_descriptors << " descriptors, 1 then 2 threads\n";
    const auto images = TrainingSet(static_cast<std::size_t>(args.train_descriptors), 3);
    VocabularyTrainOptions o;
    o.branching = 10;
    o.levels = args.train_levels;
    o.num_threads = 1;
    Vocabulary one, two;
    const double one_ms = MedianMs(1, [&] { one = Vocabulary::Train(images, o); });
    o.num_threads = 2;
    const double two_ms = MedianMs(1, [&] { two = Vocabulary::Train(images, o); });
    if (!(one == two)) std::cerr << "bench: warning: thread counts gave different vocabularies\n";
    rows.push_back({"train k=10 L=" + std::to_string(args.train_levels) + ", 2 threads", two_ms, "same, 1 thread", one_ms});
  }
  fs::remove(ldv);
  fs::remove(txt);

  std::printf("%-48s %12s   %-36s %12s %8s\n", "benchmark (median)", "ours ms", "baseline", "base ms", "ratio");
  bool first = true;
  for (const Row& r : rows) {
    const double ratio = r.baseline_ms > 0 ? r.ours_ms / r.baseline_ms : 0.0;
    std::printf("%-48s %12.3f   %-36s %12.3f %8.3f\n", r.name.c_str(), r.ours_ms, r.baseline_name.c_str(), r.baseline_ms, ratio);
    json << (first ? "" : ",\n") << "  \"" << r.name << "\": {\"ours_ms\": " << r.ours_ms << ", \"baseline\": \"" << r.baseline_name
         << "\", \"baseline_ms\": " << r.baseline_ms << ", \"ratio\": " << ratio << "}";
    first = false;
  }
  json << "\n}\n";
  if (!args.out.empty()) internal::WriteFileAtomically(args.out, json.str());
  return kExitOk;
}

}  // namespace

void AddBenchCommand(CLI::App& app, Action* action) {
  CLI::App* root = app.add_subcommand("bench", "Benchmarks, each beside a baseline measured in the same run");
  root->require_subcommand(1);
  auto detector_args = std::make_shared<DetectorBenchArgs>();
  CLI::App* detector = root->add_subcommand("detector", "Per-frame pipeline cost vs ORB alone; query time vs database size");
  CommonRunOptionsHelp help;
  help.vocab = "Vocabulary file (e.g. OUT/vocabulary.ldv of a run); index.method vocabulary_tree needs it";
  AddCommonRunOptions(*detector, &detector_args->common, help)->check(CLI::ExistingFile);
  detector->add_option("--max-frames", detector_args->max_frames, "Use only the first N frames");
  detector->add_option("--queries", detector_args->queries, "Queries per database size")->capture_default_str();
  detector->add_option("--database-sizes", detector_args->database_sizes, "Database sizes for the query benchmark")->capture_default_str();
  detector->add_option("--dloopdetector-times", detector_args->dloopdetector_times,
                       "DLoopDetector's per-frame times on the same frames (CSV with orb_ms, detect_ms columns): prints the speed-up")
      ->check(CLI::ExistingFile);
  detector->add_option("--brute-max", detector_args->brute_max, "Brute-force baseline up to this database size")->capture_default_str();
  detector->add_flag("--query-only", detector_args->query_only, "Only the query vs database size benchmark");
  detector->add_option("--cache", detector_args->cache, "Features (and a vocabulary trained on them) from this cache folder (run --cache)");
  detector->callback([action, detector_args] { *action = [detector_args] { return RunDetectorBench(*detector_args); }; });

  AddSoakBench(root, action);
  AddFloatVocabBench(root, action);

  auto index_args = std::make_shared<IndexBenchArgs>();
  CLI::App* index = root->add_subcommand("index", "Place-index methods side by side: add / query time and memory per frame as the index grows");
  CommonRunOptionsHelp index_help;
  index_help.vocab = "Vocabulary file of the vocabulary_tree method";
  AddCommonRunOptions(*index, &index_args->common, index_help)->check(CLI::ExistingFile);
  index->add_option("--max-frames", index_args->max_frames, "Use only the first N frames of the dataset");
  index->add_option("--queries", index_args->queries, "Queries per size")->capture_default_str()->check(CLI::PositiveNumber);
  index->add_option("--sizes", index_args->sizes, "Index sizes, frames")->delimiter(',')->capture_default_str();
  index->add_option("--methods", index_args->methods, "Methods (index.method names)")->delimiter(',')->capture_default_str();
  index->add_option("--flip-bits", index_args->flip_bits, "Bits flipped per descriptor when a frame is reused")
      ->capture_default_str()->check(CLI::Range(0, 256));
  index->add_option("--seed", index_args->seed, "Seed of the bit flips")->capture_default_str();
  index->callback([action, index_args] { *action = [index_args] { return RunIndexBench(*index_args); }; });

  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = root->add_subcommand("vocab", "Transform, load, ORBvoc import and training against DBoW2-style baselines");
  bench->add_option("--repeats", args->repeats, "Repeats per measurement (median reported)")->capture_default_str()->check(CLI::PositiveNumber);
  bench->add_option("--levels", args->levels, "Depth of the k=10 benchmark vocabulary")->capture_default_str()->check(CLI::Range(1, 7));
  bench->add_option("--train-descriptors", args->train_descriptors, "Descriptors for the training benchmark")->capture_default_str()->check(CLI::PositiveNumber);
  bench->add_option("--train-levels", args->train_levels, "Depth for the training benchmark")->capture_default_str()->check(CLI::Range(1, 8));
  bench->add_flag("--skip-training", args->skip_training, "Skip the training benchmark");
  bench->add_option("--scratch", args->scratch, "Folder for temporary files");
  bench->add_option("--out", args->out, "Also write the results as JSON to this file");
  bench->callback([action, args] { *action = [args] { return RunBench(*args); }; });
}

}  // namespace loopdetect::cli
