// loopdetect vocab train | convert | info
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <thread>

#include "loopdetect/core/parallel.h"
#include "loopdetect/descriptor_set.h"
#include "loopdetect/descriptor_vocabulary.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/errors.h"
#include "loopdetect/hashbow_index.h"
#include "loopdetect/features.h"
#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "tools/commands.h"
#include "tools/image_list.h"
#include "tools/progress_bar.h"

namespace loopdetect::cli {
namespace {

struct TrainArgs {
  std::vector<std::string> image_folders;
  int branching = 10;
  int levels = 5;
  int num_features = 1000;
  int step = 1;
  std::uint64_t seed = 0;
  std::string weighting = "tf-idf";
  std::string scoring = "l1";
  int threads = 0;
  bool clahe = false;
  std::string type = "orb";  // features.type: orb, or brisk / akaze / sift / onnx (an LDKV vocabulary)
  std::string model;         // onnx
  int mini_batch = 0;        // other types: rows per mini-batch, 0 = Lloyd
  int mini_batch_iterations = 100;
  std::string out;
  int hash_bits = 16;   // vocab hashbow-bits
  int hash_tables = 1;
};

// The images of the folders, every step-th of each.
std::vector<std::string> TrainingImages(const TrainArgs& args) {
  if (args.step < 1) throw InvalidArgumentError("--step must be >= 1");
  std::vector<std::string> images;
  for (const std::string& folder : args.image_folders) {
    const std::vector<std::string> listed = ListImages(folder);
    for (std::size_t i = 0; i < listed.size(); i += static_cast<std::size_t>(args.step)) images.push_back(listed[i]);
  }
  return images;
}

// Extracts descriptors of every image on all threads, one extractor per thread.
std::vector<std::vector<Descriptor256>> ExtractAll(const std::vector<std::string>& images,
                                                   const FeatureExtractorOptions& options, int threads) {
  std::vector<std::vector<Descriptor256>> descriptors(images.size());
  ProgressBar bar("features", images.size());
  std::atomic<std::size_t> done{0};
  internal::ParallelForChunks(images.size(), threads, 4, [&](std::size_t begin, std::size_t end) {
    const FeatureExtractor extractor(options);
    for (std::size_t i = begin; i < end; ++i) {
      descriptors[i] = extractor.ExtractFromFile(images[i]).descriptors;
      bar.Update(++done);
    }
  });
  bar.Finish();
  return descriptors;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A DescriptorVocabulary (file LDKV) of brisk / akaze / sift / onnx features.
int RunTrainDescriptorVocabulary(const TrainArgs& args) {
  for (const char* orb_only : {".ldv", ".txt", ".yml", ".yml.gz"})
    if (EndsWith(args.out, orb_only))
      throw InvalidArgumentError("--out " + args.out + ": " + orb_only + " holds ORB vocabularies; a " + args.type +
                                 " vocabulary is written as LDKV (name it .ldkv)");
  DescriptorVocabularyOptions options;
  options.branching = args.branching;
  options.levels = args.levels;
  options.seed = args.seed;
  options.weighting = ParseWeighting(args.weighting);
  options.scoring = ParseScoring(args.scoring);
  options.mini_batch_size = args.mini_batch;
  options.mini_batch_iterations = args.mini_batch_iterations;
  options.Check();
  DescriptorExtractorOptions feature_options;
  feature_options.type = ParseFeatureType(args.type);
  feature_options.num_features = args.num_features;
  feature_options.model = args.model;
  feature_options.clahe = args.clahe;
  feature_options.Check();
  const std::vector<std::string> images = TrainingImages(args);
  std::cerr << "training on " << images.size() << " images (" << args.type << "), k=" << options.branching << " L=" << options.levels << "\n";
  std::vector<DescriptorSet> sets(images.size());
  {
    ProgressBar bar("features", images.size());
    std::atomic<std::size_t> done{0};
    // A network is loaded once: one extractor for all images (OpenCV's DNN threads itself).
    const bool onnx = feature_options.type == FeatureType::kOnnx;
    internal::ParallelForChunks(images.size(), onnx ? 1 : internal::ResolveThreads(args.threads), onnx ? std::max<std::size_t>(images.size(), 1) : 4,
                                [&](std::size_t begin, std::size_t end) {
                                  const DescriptorExtractor extractor(feature_options);
                                  for (std::size_t i = begin; i < end; ++i) {
                                    sets[i] = extractor.ExtractFromFile(images[i]);
                                    bar.Update(++done);
                                  }
                                });
    bar.Finish();
  }
  std::size_t total = 0;
  for (const DescriptorSet& d : sets) total += d.size();
  if (total == 0)
    throw Error("cannot train a vocabulary on " + CLI::detail::join(args.image_folders, ", ") + ": its images have no " + args.type +
                " features (blank images?)");
  const auto start = internal::SteadyClock::now();
  const DescriptorVocabulary vocabulary = DescriptorVocabulary::Train(sets, options);
  const double seconds = internal::SecondsSince(start);
  vocabulary.Save(args.out);
  std::cout << "vocabulary: " << args.out << "\n"
            << "format: ldkv\n"
            << "descriptor: " << vocabulary.Description() << "\n"
            << "images: " << images.size() << "\n"
            << "descriptors: " << total << "\n"
            << "words: " << vocabulary.num_words() << "\n"
            << "nodes: " << vocabulary.num_nodes() << "\n"
            << "training_seconds: " << seconds << "\n";
  return kExitOk;
}

int RunTrain(const TrainArgs& args) {
  if (args.type != "orb") return RunTrainDescriptorVocabulary(args);
  if (!args.model.empty() || args.mini_batch != 0)
    throw InvalidArgumentError("--model and --mini-batch are for --type brisk / akaze / sift / onnx (ORB's tree trains with Lloyd)");
  VocabularyTrainOptions options;
  options.branching = args.branching;
  options.levels = args.levels;
  options.seed = args.seed;
  options.weighting = ParseWeighting(args.weighting);
  options.scoring = ParseScoring(args.scoring);
  options.num_threads = args.threads;
  options.Check();
  FeatureExtractorOptions feature_options;
  feature_options.num_features = args.num_features;
  feature_options.clahe = args.clahe;
  feature_options.Check();
  const std::vector<std::string> images = TrainingImages(args);
  std::cerr << "training on " << images.size() << " images, k=" << options.branching << " L=" << options.levels << "\n";
  const auto descriptors = ExtractAll(images, feature_options, internal::ResolveThreads(args.threads));
  std::size_t total = 0;
  for (const auto& d : descriptors) total += d.size();
  if (total == 0)  // bad data, not bad arguments: exit 1, as `run` does
    throw Error("cannot train a vocabulary on " + CLI::detail::join(args.image_folders, ", ") +
                ": its images have no features (blank images?)");
  ProgressBar bar("k-means ", total * static_cast<std::size_t>(options.levels));
  const auto start = internal::SteadyClock::now();
  const Vocabulary vocabulary = Vocabulary::Train(descriptors, options, [&](std::size_t done, std::size_t) { bar.Update(done); });
  bar.Finish();
  const double seconds = internal::SecondsSince(start);
  vocabulary.Save(args.out);
  std::cout << "vocabulary: " << args.out << "\n"
            << "images: " << images.size() << "\n"
            << "descriptors: " << total << "\n"
            << "words: " << vocabulary.num_words() << "\n"
            << "nodes: " << vocabulary.num_nodes() << "\n"
            << "training_seconds: " << seconds << "\n";
  return kExitOk;
}

// HashBoW's trained bit positions (index.hashbow.bit_selection trained): the bits that maximise
// the entropy of the codes over the images' descriptors.
int RunHashBowBits(const TrainArgs& args) {
  FeatureExtractorOptions feature_options;
  feature_options.num_features = args.num_features;
  feature_options.clahe = args.clahe;
  feature_options.Check();
  HashBowOptions check;  // the same ranges as the index's
  check.bits = args.hash_bits;
  check.num_tables = args.hash_tables;
  check.group_bits = 0;  // not this command's
  check.Check();
  const std::vector<std::string> images = TrainingImages(args);
  std::cerr << "training " << args.hash_tables << " x " << args.hash_bits << " HashBoW bits on " << images.size() << " images\n";
  std::vector<Descriptor256> all;
  for (const auto& d : ExtractAll(images, feature_options, internal::ResolveThreads(args.threads))) all.insert(all.end(), d.begin(), d.end());
  if (all.empty())
    throw Error("cannot train HashBoW bits on " + CLI::detail::join(args.image_folders, ", ") + ": its images have no features (blank images?)");
  const auto start = internal::SteadyClock::now();
  const HashBowBits bits = TrainHashBowBits(all, args.hash_bits, args.hash_tables);
  const double seconds = internal::SecondsSince(start);
  SaveHashBowBits(bits, args.out);
  std::cout << "hashbow bits: " << args.out << "\n"
            << "images: " << images.size() << "\n"
            << "descriptors: " << all.size() << "\n"
            << "bits_per_table: " << bits.bits_per_table << "\n"
            << "tables: " << bits.num_tables() << "\n"
            << "training_seconds: " << seconds << "\n";
  return kExitOk;
}

std::string Hex(std::uint64_t x) {
  char text[32];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(x));
  return text;
}

// A binary vocabulary's header only: on a 1M-word file, loading it (reading and hashing 63 MB,
// validating the tree) takes several times the CLI's start-up. `full` loads any format.
int RunInfo(const std::string& path, bool full) {
  char magic[sizeof(internal::kVocabularyMagic)] = {};
  std::ifstream(path, std::ios::binary).read(magic, sizeof(magic));
  if (!full && std::memcmp(magic, internal::kVocabularyMagic, sizeof(magic)) == 0) {
    const internal::BinaryVocabularyHeader h = internal::ReadBinaryVocabularyHeader(path);
    std::cout << "file: " << path << "\n"
              << "format: ldv version " << h.version << "\n"
              << "k: " << h.branching << "\n"
              << "L: " << h.levels << "\n"
              << "words: " << h.num_words << "\n"
              << "nodes: " << h.num_nodes << "\n"
              << "weighting: " << ToString(h.weighting) << "\n"
              << "scoring: " << ToString(h.scoring) << "\n"
              << "descriptor: orb-256\n"
              << "file_checksum: " << Hex(h.stored_checksum) << " (stored, NOT verified)\n"
              << "integrity: header read and checked against the file size only; --full verifies the checksum, "
                 "validates the tree and prints max_depth and the content checksum\n";
    return kExitOk;
  }
  if (std::memcmp(magic, "LDKV", 4) == 0) {  // a DescriptorVocabulary: loading it verifies its checksum
    const DescriptorVocabulary v = DescriptorVocabulary::Load(path);
    std::cout << "file: " << path << "\n"
              << "format: ldkv\n"
              << "k: " << v.branching() << "\n"
              << "L: " << v.levels() << "\n"
              << "words: " << v.num_words() << "\n"
              << "nodes: " << v.num_nodes() << "\n"
              << "weighting: " << ToString(v.weighting()) << "\n"
              << "scoring: " << ToString(v.scoring()) << "\n"
              << "descriptor: " << DescribeKind(v.kind(), v.width()) << "\n"
              << "integrity: file checksum verified\n";
    return kExitOk;
  }
  const Vocabulary v = Vocabulary::Load(path);
  int max_depth = 0;
  for (NodeId n = 0; n < v.num_nodes(); ++n) max_depth = std::max(max_depth, v.depth(n));
  const bool binary = std::memcmp(magic, internal::kVocabularyMagic, sizeof(magic)) == 0;
  std::cout << "file: " << path << "\n"
            << "k: " << v.branching() << "\n"
            << "L: " << v.levels() << "\n"
            << "words: " << v.num_words() << "\n"
            << "nodes: " << v.num_nodes() << "\n"
            << "max_depth: " << max_depth << "\n"
            << "weighting: " << ToString(v.weighting()) << "\n"
            << "scoring: " << ToString(v.scoring()) << "\n"
            << "descriptor: orb-256\n"
            << "checksum: " << Hex(v.checksum()) << "\n"
            << "integrity: " << (binary ? "file checksum verified, " : "") << "tree validated\n";
  return kExitOk;
}

int RunConvert(const std::string& in, const std::string& out) {
  const Vocabulary v = Vocabulary::Load(in);
  v.Save(out);
  std::cout << "converted " << in << " -> " << out << " (" << v.num_words() << " words)\n";
  return kExitOk;
}

}  // namespace

void AddVocabCommands(CLI::App& app, Action* action) {
  CLI::App* vocab = app.add_subcommand("vocab", "Train, convert and inspect vocabularies");
  vocab->require_subcommand(1);

  auto train_args = std::make_shared<TrainArgs>();
  CLI::App* train = vocab->add_subcommand("train", "Train a hierarchical k-means vocabulary on image folders");
  train->add_option("--images", train_args->image_folders, "Folder of training images (repeatable)")->required()->check(CLI::ExistingDirectory);
  train->add_option("--k", train_args->branching, "Branching factor")->capture_default_str();
  train->add_option("--levels,-L", train_args->levels, "Depth of the tree")->capture_default_str();
  train->add_option("--features", train_args->num_features, "Features per image")->capture_default_str();
  train->add_option("--type", train_args->type,
                    "Features: orb (a Descriptor256 tree: .ldv / .txt / .yml), or brisk, akaze, sift, onnx (an LDKV file, "
                    "for the benchmark's vocabulary.file)")
      ->capture_default_str();
  train->add_option("--model", train_args->model, "ONNX model (--type onnx)")->check(CLI::ExistingFile);
  train->add_option("--mini-batch", train_args->mini_batch, "Other types: rows per mini-batch k-means batch (0 = Lloyd)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  train->add_option("--mini-batch-iterations", train_args->mini_batch_iterations, "Mini-batches per node")
      ->capture_default_str()->check(CLI::PositiveNumber);
  train->add_option("--step", train_args->step, "Use every N-th image of each folder")->capture_default_str();
  train->add_option("--seed", train_args->seed, "Seed of k-means++")->capture_default_str();
  train->add_option("--weighting", train_args->weighting, "tf-idf, tf, idf or binary")->capture_default_str();
  train->add_option("--scoring", train_args->scoring, "l1, l2, chi-square, kl, bhattacharyya or dot-product")->capture_default_str();
  train->add_option("--threads", train_args->threads, "Worker threads (0 = all cores)")->capture_default_str();
  train->add_flag("--clahe", train_args->clahe, "Equalise images with CLAHE before ORB");
  train->add_option("--out", train_args->out, "Output file: .ldv (binary), .txt (ORBvoc), .yml[.gz] (DBoW2)")->required();
  train->callback([action, train_args] { *action = [train_args] { return RunTrain(*train_args); }; });

  auto bits_args = std::make_shared<TrainArgs>();
  CLI::App* bits = vocab->add_subcommand("hashbow-bits", "Train HashBoW bit positions (entropy-maximising) on image folders");
  bits->add_option("--images", bits_args->image_folders, "Folder of training images (repeatable)")->required()->check(CLI::ExistingDirectory);
  bits->add_option("--bits", bits_args->hash_bits, "Bits per hash table (4..24)")->capture_default_str();
  bits->add_option("--tables", bits_args->hash_tables, "Hash tables (1..8)")->capture_default_str();
  bits->add_option("--features", bits_args->num_features, "ORB features per image")->capture_default_str();
  bits->add_option("--step", bits_args->step, "Use every N-th image of each folder")->capture_default_str();
  bits->add_option("--threads", bits_args->threads, "Worker threads (0 = all cores)")->capture_default_str();
  bits->add_flag("--clahe", bits_args->clahe, "Equalise images with CLAHE before ORB");
  bits->add_option("--out", bits_args->out, "Output bits file (for index.hashbow.bits_file)")->required();
  bits->callback([action, bits_args] { *action = [bits_args] { return RunHashBowBits(*bits_args); }; });

  auto convert_in = std::make_shared<std::string>();
  auto convert_out = std::make_shared<std::string>();
  CLI::App* convert = vocab->add_subcommand("convert", "Convert between vocabulary formats (by extension)");
  convert->add_option("in", *convert_in, "Input vocabulary (.ldv, ORBvoc .txt, DBoW2 .yml/.yml.gz)")->required();
  convert->add_option("out", *convert_out, "Output vocabulary (.ldv, .txt, .yml, .yml.gz)")->required();
  convert->callback([action, convert_in, convert_out] { *action = [convert_in, convert_out] { return RunConvert(*convert_in, *convert_out); }; });

  auto info_file = std::make_shared<std::string>();
  CLI::App* info = vocab->add_subcommand("info", "Print a vocabulary's parameters");
  auto info_full = std::make_shared<bool>(false);
  info->add_option("file", *info_file, "Vocabulary file")->required();
  info->add_flag("--full", *info_full,
                 "Load the whole vocabulary: verify the checksum, validate the tree, print max_depth and the content checksum "
                 "(without it a .ldv file's header only is read)");
  info->callback([action, info_file, info_full] { *action = [info_file, info_full] { return RunInfo(*info_file, *info_full); }; });
}

}  // namespace loopdetect::cli
