// loopdetect benchmark: the grid of datasets x features x place-recognition methods of a YAML
// file, scored as image retrieval (recall@K, top-1, mAP) and timed; one row per cell.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <numeric>

#include "loopdetect/config.h"
#include "loopdetect/core/file_util.h"
#include "loopdetect/core/timing.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/retrieval_datasets.h"
#include "loopdetect/retrieval_metrics.h"
#include "tools/benchmark_config.h"
#include "tools/benchmark_outputs.h"
#include "tools/commands.h"
#include "tools/descriptor_retrieval.h"
#include "tools/plots.h"
#include "tools/retrieval_engine.h"
#include "tools/run_setup.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

struct BenchmarkArgs {
  std::string config;
  std::string out;
};

// Feature types of the DescriptorSet path (orb has its own Descriptor256 path).
bool IsDescriptorSetType(const std::string& type) { return type == "brisk" || type == "akaze" || type == "sift" || type == "onnx"; }

RetrievalDataset ReadBenchmarkDataset(const BenchmarkDataset& d) {
  const RetrievalDatasetType type = ParseRetrievalDatasetType(d.type);
  auto need = [&](const std::string& value, const char* key) {
    if (value.empty()) throw InvalidArgumentError("dataset " + d.name + " (type " + d.type + "): no " + key);
  };
  switch (type) {
    case RetrievalDatasetType::kGroups:
      need(d.images, "images");
      need(d.groups, "groups");
      return ReadGroupsRetrieval(d.images, d.groups);
    case RetrievalDatasetType::kUkbench:
      need(d.images, "images");
      return ReadUkbench(d.images);
    case RetrievalDatasetType::kHolidays:
      need(d.images, "images");
      return ReadHolidays(d.images);
    case RetrievalDatasetType::kOxford:
      need(d.images, "images");
      need(d.gt, "gt");
      return ReadOxford(d.images, d.gt);
    case RetrievalDatasetType::kSequence: {
      need(d.root, "root");
      DatasetOptions options;
      options.type = DatasetType::kKitti;
      options.root = d.root;
      options.sequence = d.sequence;
      options.stride = d.stride;
      options.max_frames = d.max_frames;
      options.Check();
      const Dataset dataset = Dataset::Open(options);
      if (!dataset.has_positions()) throw IoError(d.root + ": sequence " + d.sequence + " has no poses: no ground truth for place recognition");
      d.ground_truth.Check();
      const GroundTruth gt = GroundTruth::FromPositions(dataset.frames(), d.ground_truth);
      SequenceRetrievalOptions sequence;
      sequence.dislocal_s = d.dislocal_s;
      return MakeSequenceRetrieval(dataset, gt, sequence);
    }
  }
  throw InvalidArgumentError("dataset " + d.name + ": unknown type " + d.type);
}

// The vocabulary of a dataset: its file, or trained on every step-th image of it.
std::shared_ptr<const Vocabulary> DatasetVocabulary(const BenchmarkDataset& d, const RetrievalFeatures& features, int threads,
                                                    std::string* description) {
  if (!d.vocabulary_file.empty()) {
    *description = d.vocabulary_file;
    return std::make_shared<const Vocabulary>(Vocabulary::Load(d.vocabulary_file));
  }
  VocabularyTrainOptions options;
  options.branching = d.vocabulary_k;
  options.levels = d.vocabulary_levels;
  options.seed = d.vocabulary_seed;
  options.num_threads = threads;
  std::vector<std::vector<Descriptor256>> training;
  for (std::size_t i = 0; i < features.images.size(); i += static_cast<std::size_t>(d.vocabulary_step)) training.push_back(features.images[i]);
  *description = "trained on the dataset (k=" + std::to_string(options.branching) + ", L=" + std::to_string(options.levels) + ", seed " +
                 std::to_string(options.seed) + (d.vocabulary_step > 1 ? ", every " + std::to_string(d.vocabulary_step) + "th image" : "") + ")";
  return TrainRetrievalVocabulary(training, options);
}

// One method on one dataset's features: index, queries, scores, times.
BenchmarkRow RunCell(const RunConfig& config, const RetrievalDataset& dataset, const RetrievalFeatures& features,
                     const std::shared_ptr<const Vocabulary>& vocabulary, int max_k) {
  BenchmarkRow row;
  std::unique_ptr<PlaceIndex> index = MakeRunIndex(config, vocabulary);
  row.index = index->Description();
  const RetrievalQueries queries = RunRetrievalQueries(index.get(), dataset, features);
  std::vector<std::vector<int>> ranked(queries.rankings.size());
  for (std::size_t q = 0; q < ranked.size(); ++q)
    for (const QueryResult& r : queries.rankings[q]) ranked[q].push_back(static_cast<int>(r.frame));
  row.add_ms = std::accumulate(queries.add_ms.begin(), queries.add_ms.end(), 0.0);
  row.query_ms = std::accumulate(queries.query_ms.begin(), queries.query_ms.end(), 0.0);
  row.scores = ScoreBenchmark(ranked, dataset.queries, max_k);
  return row;
}

DescriptorExtractorOptions DescriptorOptionsOf(const BenchmarkFeatures& f) {
  DescriptorExtractorOptions o;
  o.type = ParseFeatureType(f.type);
  o.num_features = f.num_features;
  o.model = f.model;
  o.onnx_layout = ParseOnnxLayout(f.layout);
  o.onnx_input_width = f.input_width;
  o.onnx_input_height = f.input_height;
  o.clahe = f.clahe;
  o.equalize_histogram = f.equalize;
  return o;
}

// One features entry of the DescriptorSet path on one dataset: its features, then every method:
// vocabulary_tree through a DescriptorVocabulary and DescriptorDatabase; hashbow and hbst are
// built for 256-bit descriptors and say so.
void RunDescriptorFeatures(const BenchmarkConfig& config, const std::vector<RunConfig>& method_configs, const BenchmarkDataset& d,
                           const RetrievalDataset& dataset, const BenchmarkFeatures& f, std::size_t cells, std::size_t* cell,
                           std::vector<BenchmarkRow>* rows) {
  DescriptorRetrievalFeatures features;
  double extract_ms_per_image = 0.0;
  std::string features_error;
  try {
    features = ExtractDescriptorRetrievalFeatures(dataset, DescriptorOptionsOf(f), config.threads);
    const double total = std::accumulate(features.image_ms.begin(), features.image_ms.end(), 0.0) + features.region_ms;
    extract_ms_per_image = dataset.images.empty() ? 0.0 : total / static_cast<double>(dataset.images.size());
  } catch (const Error& e) {
    features_error = e.what();
    std::cerr << "error: dataset " << d.name << ", features " << f.name << ": " << e.what() << "\n";
  }
  DescriptorKind kind = DescriptorKind::kLearned;
  int width = 0;
  for (const DescriptorSet& s : features.images)
    if (!s.empty()) {
      kind = s.kind;
      width = s.width;
      break;
    }
  std::shared_ptr<const DescriptorVocabulary> vocabulary;
  std::string vocabulary_description, vocabulary_error;
  for (std::size_t mi = 0; mi < config.methods.size(); ++mi) {
    const BenchmarkMethod& m = config.methods[mi];
    const RunConfig& index_config = method_configs[mi];
    ++*cell;
    std::cerr << "[" << *cell << "/" << cells << "] " << d.name << " / " << f.name << " / " << m.name << "\n";
    BenchmarkRow row;
    try {
      if (!features_error.empty()) throw InvalidArgumentError(features_error);
      if (index_config.index.method != IndexMethod::kVocabularyTree) {
        row.status = "unsupported";
        row.error = width == 0 ? "no descriptors"
                    : IsBinary(kind)
                        ? m.method + " indexes 256-bit binary descriptors (Descriptor256); " + f.name + " gives " + DescribeKind(kind, width)
                        : "HBST/HashBoW on float descriptors: " + m.method + " indexes 256-bit binary descriptors; " + f.name + " gives " +
                              DescribeKind(kind, width);
      } else {
        if (!vocabulary && vocabulary_error.empty()) {
          try {
            if (!d.vocabulary_file.empty()) {
              auto v = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Load(d.vocabulary_file));
              v->CheckKind(kind, width);
              vocabulary = v;
              vocabulary_description = d.vocabulary_file + " (" + vocabulary->Description() + ")";
            } else {
              DescriptorVocabularyOptions options;
              options.branching = d.vocabulary_k;
              options.levels = d.vocabulary_levels;
              options.seed = d.vocabulary_seed;
              std::vector<DescriptorSet> training;
              for (std::size_t i = 0; i < features.images.size(); i += static_cast<std::size_t>(d.vocabulary_step)) training.push_back(features.images[i]);
              vocabulary = std::make_shared<const DescriptorVocabulary>(DescriptorVocabulary::Train(training, options));
              vocabulary_description = "trained on the dataset (" + vocabulary->Description() + ", seed " + std::to_string(options.seed) +
                                       (d.vocabulary_step > 1 ? ", every " + std::to_string(d.vocabulary_step) + "th image" : "") + ")";
            }
          } catch (const Error& e) {
            vocabulary_error = std::string("vocabulary: ") + e.what();
          }
        }
        if (!vocabulary_error.empty()) throw InvalidArgumentError(vocabulary_error);
        const RetrievalQueries queries = RunDescriptorRetrievalQueries(*vocabulary, dataset, features);
        std::vector<std::vector<int>> ranked(queries.rankings.size());
        for (std::size_t q = 0; q < ranked.size(); ++q)
          for (const QueryResult& r : queries.rankings[q]) ranked[q].push_back(static_cast<int>(r.frame));
        row.add_ms = std::accumulate(queries.add_ms.begin(), queries.add_ms.end(), 0.0);
        row.query_ms = std::accumulate(queries.query_ms.begin(), queries.query_ms.end(), 0.0);
        row.scores = ScoreBenchmark(ranked, dataset.queries, config.max_k);
        row.vocabulary = vocabulary_description;
        row.index = "descriptor vocabulary + inverted index (" + ToString(vocabulary->scoring()) + ")";
      }
    } catch (const Error& e) {
      std::cerr << "error: " << d.name << " / " << f.name << " / " << m.name << ": " << e.what() << "\n";
      row = BenchmarkRow();
      row.status = "error";
      row.error = e.what();
    }
    row.method = m.name;
    row.features = f.name;
    row.dataset = d.name;
    row.images = static_cast<int>(dataset.images.size());
    row.map_definition = BenchmarkApDefinition(dataset.type);
    row.extract_ms_per_image = extract_ms_per_image;
    if (row.status == "ok")
      std::cerr << "  top-1 " << FormatNumber("%.1f", row.scores.top1_percent) << " %, R@5 " << FormatNumber("%.3f", row.scores.RecallAt(5))
                << ", mAP " << FormatNumber("%.3f", row.map()) << ", extract " << FormatNumber("%.1f", extract_ms_per_image) << " ms/image\n";
    rows->push_back(row);
  }
}

int RunBenchmark(const BenchmarkArgs& args) {
  const BenchmarkConfig config = LoadBenchmarkConfig(args.config);
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec) throw IoError(args.out + ": cannot create the output folder: " + ec.message());
  // Every method's index configuration first: a bad index.* key is the file's error, not a cell's.
  std::vector<RunConfig> method_configs;
  {
    std::vector<std::string> problems;
    for (const BenchmarkMethod& m : config.methods) {
      try {
        method_configs.push_back(RetrievalIndexConfig(m.method, m.sets, "method " + m.name + ":"));
      } catch (const Error& e) {
        problems.push_back(e.what());
      }
    }
    if (!problems.empty()) throw ConfigError(args.config, problems);
  }
  const std::size_t cells = config.datasets.size() * config.features.size() * config.methods.size();
  std::size_t cell = 0;
  std::vector<BenchmarkRow> rows;
  auto add_rows = [&](const BenchmarkDataset& d, const BenchmarkFeatures* only_features, const std::string& status, const std::string& error) {
    for (const BenchmarkFeatures& f : config.features) {
      if (only_features && &f != only_features) continue;
      for (const BenchmarkMethod& m : config.methods) {
        BenchmarkRow row;
        row.method = m.name;
        row.features = f.name;
        row.dataset = d.name;
        row.status = status;
        row.error = error;
        rows.push_back(row);
        ++cell;
      }
    }
  };
  for (const BenchmarkDataset& d : config.datasets) {
    std::cerr << "dataset " << d.name << " (" << d.type << ")\n";
    RetrievalDataset dataset;
    try {
      dataset = ReadBenchmarkDataset(d);
    } catch (const Error& e) {
      std::cerr << "error: dataset " << d.name << ": " << e.what() << "\n";
      add_rows(d, nullptr, "error", e.what());
      continue;
    }
    for (const std::string& w : dataset.warnings) std::cerr << "warning: " << d.name << ": " << w << "\n";
    std::cerr << "  " << dataset.images.size() << " images, " << dataset.queries.size() << " queries\n";
    for (const BenchmarkFeatures& f : config.features) {
      if (IsDescriptorSetType(f.type)) {
        RunDescriptorFeatures(config, method_configs, d, dataset, f, cells, &cell, &rows);
        continue;
      }
      if (f.type != "orb") {
        add_rows(d, &f, "unsupported", "features type '" + f.type + "' is not implemented (implemented: orb, brisk, akaze, sift, onnx)");
        continue;
      }
      RetrievalFeatures features;
      std::shared_ptr<const Vocabulary> vocabulary;
      std::string vocabulary_description = "none (online method)";
      double extract_ms_per_image = 0.0;
      try {
        FeatureExtractorOptions options;
        options.num_features = f.num_features;
        features = ExtractRetrievalFeatures(dataset, options, config.threads);
        const double total = std::accumulate(features.image_ms.begin(), features.image_ms.end(), 0.0) + features.region_ms;
        extract_ms_per_image = dataset.images.empty() ? 0.0 : total / static_cast<double>(dataset.images.size());
      } catch (const Error& e) {
        std::cerr << "error: dataset " << d.name << ", features " << f.name << ": " << e.what() << "\n";
        add_rows(d, &f, "error", e.what());
        continue;
      }
      std::string vocabulary_error;
      for (std::size_t mi = 0; mi < config.methods.size(); ++mi) {
        const BenchmarkMethod& m = config.methods[mi];
        const RunConfig& index_config = method_configs[mi];
        ++cell;
        std::cerr << "[" << cell << "/" << cells << "] " << d.name << " / " << f.name << " / " << m.name << "\n";
        BenchmarkRow row;
        try {
          std::shared_ptr<const Vocabulary> cell_vocabulary;
          if (index_config.index.method == IndexMethod::kVocabularyTree) {
            if (!vocabulary && vocabulary_error.empty()) {
              try {
                vocabulary = DatasetVocabulary(d, features, config.threads, &vocabulary_description);
              } catch (const Error& e) {
                vocabulary_error = std::string("vocabulary: ") + e.what();
              }
            }
            if (!vocabulary_error.empty()) throw InvalidArgumentError(vocabulary_error);
            cell_vocabulary = vocabulary;
          }
          row = RunCell(index_config, dataset, features, cell_vocabulary, config.max_k);
          row.vocabulary = cell_vocabulary ? vocabulary_description : "none (online method)";
        } catch (const Error& e) {
          std::cerr << "error: " << d.name << " / " << f.name << " / " << m.name << ": " << e.what() << "\n";
          row = BenchmarkRow();
          row.status = "error";
          row.error = e.what();
        }
        row.method = m.name;
        row.features = f.name;
        row.dataset = d.name;
        row.images = static_cast<int>(dataset.images.size());
        row.map_definition = BenchmarkApDefinition(dataset.type);
        row.extract_ms_per_image = extract_ms_per_image;
        if (row.status == "ok") {
          std::cerr << "  top-1 " << FormatNumber("%.1f", row.scores.top1_percent) << " %, R@5 " << FormatNumber("%.3f", row.scores.RecallAt(5))
                    << ", mAP " << FormatNumber("%.3f", row.map()) << ", add " << FormatNumber("%.0f", row.add_ms) << " ms, query "
                    << FormatNumber("%.0f", row.query_ms) << " ms\n";
        }
        rows.push_back(row);
      }
    }
  }
  internal::WriteFileAtomically(args.out + "/benchmark.csv", BenchmarkCsv(rows));
  internal::WriteFileAtomically(args.out + "/benchmark.md", BenchmarkMarkdown(rows));
  internal::WriteFileAtomically(args.out + "/recall_at_k.csv", RecallAtKCsv(rows));
  WriteRecallAtKPlot(args.out + "/recall_at_k.png", rows);
  WriteTimeVsAccuracyPlot(args.out + "/time_vs_accuracy.png", rows);
  int ok = 0;
  for (const BenchmarkRow& r : rows) ok += r.status == "ok";
  std::cout << BenchmarkMarkdown(rows) << "\n"
            << ok << " of " << rows.size() << " cells ran; wrote " << args.out << "/benchmark.csv, benchmark.md, recall_at_k.csv, "
            << "recall_at_k.png, time_vs_accuracy.png\n";
  return kExitOk;
}

}  // namespace

void AddBenchmarkCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<BenchmarkArgs>();
  CLI::App* benchmark = app.add_subcommand(
      "benchmark", "Retrieval / place-recognition benchmark suite: every dataset x features x method of a YAML file");
  benchmark->add_option("--config", args->config, "YAML file: datasets, methods, features (see config/benchmark_demo.yaml)")->required();
  benchmark->add_option("--out", args->out, "Folder for benchmark.csv, benchmark.md, recall_at_k.csv and the figures")->required();
  benchmark->callback([action, args] { *action = [args] { return RunBenchmark(*args); }; });
}

}  // namespace loopdetect::cli
