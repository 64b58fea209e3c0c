#include "tools/benchmark_runner.h"

#include <filesystem>
#include <memory>
#include <numeric>

#include "loopdetect/core/file_util.h"
#include "loopdetect/dataset.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"
#include "loopdetect/retrieval_metrics.h"
#include "tools/descriptor_retrieval.h"
#include "tools/plots.h"
#include "tools/retrieval_engine.h"
#include "tools/run_setup.h"
#include "tools/text_format.h"

namespace loopdetect::cli {
namespace {

constexpr const char* kNoVocabulary = "none (online method)";

// Feature types of the DescriptorSet path (orb has its own Descriptor256 path).
bool IsDescriptorSetType(const std::string& type) { return type == "brisk" || type == "akaze" || type == "sift" || type == "onnx"; }

std::string TrainedDescription(const BenchmarkDataset& d, const std::string& what) {
  return "trained on the dataset (" + what + (d.vocabulary_step > 1 ? ", every " + std::to_string(d.vocabulary_step) + "th image" : "") +
         ")";
}

// The vocabulary of a dataset's ORB features: its file, or trained on every step-th image.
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
  options.scoring = ParseScoring(d.vocabulary_scoring);
  options.num_threads = threads;
  std::vector<std::vector<Descriptor256>> training;
  for (std::size_t i = 0; i < features.images.size(); i += static_cast<std::size_t>(d.vocabulary_step)) training.push_back(features.images[i]);
  *description = TrainedDescription(d, "k=" + std::to_string(options.branching) + ", L=" + std::to_string(options.levels) + ", seed " +
                                           std::to_string(options.seed) +
                                           (options.scoring != ScoringType::kL1 ? ", " + ToString(options.scoring) : ""));
  return TrainRetrievalVocabulary(training, options);
}

// The vocabulary of a dataset's DescriptorSet features: its file (of their kind), or trained.
std::shared_ptr<const DescriptorVocabulary> DatasetDescriptorVocabulary(const BenchmarkDataset& d, const DescriptorRetrievalFeatures& features,
                                                                        DescriptorKind kind, int width, std::string* description) {
  if (!d.vocabulary_file.empty()) {
    auto v = std::make_shared<DescriptorVocabulary>(DescriptorVocabulary::Load(d.vocabulary_file));
    v->CheckKind(kind, width);
    *description = d.vocabulary_file + " (" + v->Description() + ")";
    return v;
  }
  DescriptorVocabularyOptions options;
  options.branching = d.vocabulary_k;
  options.levels = d.vocabulary_levels;
  options.seed = d.vocabulary_seed;
  options.scoring = ParseScoring(d.vocabulary_scoring);
  options.mini_batch_size = d.vocabulary_mini_batch;
  options.mini_batch_iterations = d.vocabulary_mini_batch_iterations;
  std::vector<DescriptorSet> training;
  for (std::size_t i = 0; i < features.images.size(); i += static_cast<std::size_t>(d.vocabulary_step)) training.push_back(features.images[i]);
  auto v = std::make_shared<const DescriptorVocabulary>(DescriptorVocabulary::Train(training, options));
  *description = TrainedDescription(d, v->Description() + ", seed " + std::to_string(options.seed) +
                                           (options.mini_batch_size > 0 ? ", mini-batch " + std::to_string(options.mini_batch_size) + " x " +
                                                                              std::to_string(options.mini_batch_iterations)
                                                                        : ""));
  return v;
}

// A vocabulary built on the first method that needs it; its failure is every such method's.
template <typename V>
struct LazyVocabulary {
  std::shared_ptr<const V> vocabulary;
  std::string description;
  std::string error;

  template <typename Build>
  const V& Get(Build build) {
    if (!vocabulary && error.empty()) {
      try {
        vocabulary = build(&description);
      } catch (const Error& e) {
        error = std::string("vocabulary: ") + e.what();
      }
    }
    if (!error.empty()) throw InvalidArgumentError(error);
    return *vocabulary;
  }
};

double MeanMsPerImage(const std::vector<double>& image_ms, double region_ms, std::size_t images) {
  const double total = std::accumulate(image_ms.begin(), image_ms.end(), 0.0) + region_ms;
  return images == 0 ? 0.0 : total / static_cast<double>(images);
}

// A cell's scores and times from its queries (both feature paths).
void ScoreQueries(const RetrievalQueries& queries, const RetrievalDataset& dataset, int max_k, BenchmarkRow* row) {
  std::vector<std::vector<int>> ranked(queries.rankings.size());
  for (std::size_t q = 0; q < ranked.size(); ++q)
    for (const QueryResult& r : queries.rankings[q]) ranked[q].push_back(static_cast<int>(r.frame));
  row->add_ms = std::accumulate(queries.add_ms.begin(), queries.add_ms.end(), 0.0);
  row->query_ms = std::accumulate(queries.query_ms.begin(), queries.query_ms.end(), 0.0);
  row->scores = ScoreBenchmark(ranked, dataset.queries, max_k);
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

BenchmarkRow NamedRow(const BenchmarkMethod& m, const BenchmarkFeatures& f, const BenchmarkDataset& d, const std::string& status,
                      const std::string& error) {
  BenchmarkRow row;
  row.method = m.name;
  row.features = f.name;
  row.dataset = d.name;
  row.status = status;
  row.error = error;
  return row;
}

}  // namespace

std::vector<BenchmarkGroup> BenchmarkGroups(const BenchmarkConfig& config) {
  std::vector<BenchmarkGroup> groups;
  for (std::size_t d = 0; d < config.datasets.size(); ++d)
    for (std::size_t f = 0; f < config.features.size(); ++f) groups.push_back({d, f});
  return groups;
}

std::vector<RunConfig> BenchmarkMethodConfigs(const BenchmarkConfig& config, const std::string& config_path) {
  std::vector<RunConfig> method_configs;
  std::vector<std::string> problems;
  for (const BenchmarkMethod& m : config.methods) {
    try {
      // ball_tree ranks the vocabulary tree's bags: it needs the tree's vocabulary, not an index.
      const std::string method = m.method == kBallTreeMethod ? ToString(IndexMethod::kVocabularyTree) : m.method;
      method_configs.push_back(RetrievalIndexConfig(method, m.sets, "method " + m.name + ":"));
    } catch (const Error& e) {
      problems.push_back(e.what());
    }
  }
  if (!problems.empty()) throw ConfigError(config_path, problems);
  return method_configs;
}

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

std::vector<BenchmarkRow> RunBenchmarkFeatures(const BenchmarkConfig& config, const std::vector<RunConfig>& method_configs,
                                               const BenchmarkDataset& d, const RetrievalDataset& dataset,
                                               const BenchmarkFeatures& f, BenchmarkLog* log) {
  std::ostream* err = log ? log->out : nullptr;
  std::vector<BenchmarkRow> rows;
  const bool descriptor_set = IsDescriptorSetType(f.type);
  if (!descriptor_set && f.type != "orb") {
    for (const BenchmarkMethod& m : config.methods) {
      rows.push_back(NamedRow(m, f, d, "unsupported", "features type '" + f.type + "' is not implemented (implemented: orb, brisk, akaze, sift, onnx)"));
      if (log) ++log->cell;
    }
    return rows;
  }
  // The features once for every method: the Descriptor256 path (orb) or the DescriptorSet one.
  RetrievalFeatures orb;
  DescriptorRetrievalFeatures sets;
  double extract_ms_per_image = 0.0;
  std::string features_error;
  try {
    if (descriptor_set) {
      sets = ExtractDescriptorRetrievalFeatures(dataset, DescriptorOptionsOf(f), config.threads);
      extract_ms_per_image = MeanMsPerImage(sets.image_ms, sets.region_ms, dataset.images.size());
    } else {
      FeatureExtractorOptions options;
      options.num_features = f.num_features;
      orb = ExtractRetrievalFeatures(dataset, options, config.threads);
      extract_ms_per_image = MeanMsPerImage(orb.image_ms, orb.region_ms, dataset.images.size());
    }
  } catch (const Error& e) {
    features_error = e.what();
    if (err) *err << "error: dataset " << d.name << ", features " << f.name << ": " << e.what() << "\n";
  }
  DescriptorKind kind = DescriptorKind::kLearned;
  int width = 0;
  for (const DescriptorSet& s : sets.images)
    if (!s.empty()) {
      kind = s.kind;
      width = s.width;
      break;
    }
  LazyVocabulary<Vocabulary> orb_vocabulary;
  LazyVocabulary<DescriptorVocabulary> set_vocabulary;
  for (std::size_t mi = 0; mi < config.methods.size(); ++mi) {
    const BenchmarkMethod& m = config.methods[mi];
    const RunConfig& index_config = method_configs[mi];
    if (log) ++log->cell;
    if (err) *err << "[" << log->cell << "/" << log->cells << "] " << d.name << " / " << f.name << " / " << m.name << "\n";
    BenchmarkRow row;
    try {
      if (!features_error.empty()) throw InvalidArgumentError(features_error);
      const bool tree = index_config.index.method == IndexMethod::kVocabularyTree;
      const bool ball_tree = m.method == kBallTreeMethod;
      if (!descriptor_set && ball_tree) {
        const Vocabulary& vocabulary =
            orb_vocabulary.Get([&](std::string* description) { return DatasetVocabulary(d, orb, config.threads, description); });
        ScoreQueries(RunBallTreeQueries(
                         dataset, [&](std::size_t i) { return vocabulary.Transform(orb.images[i]); },
                         [&](std::size_t q) {
                           const RetrievalQuery& query = dataset.queries[q];
                           return vocabulary.Transform(query.has_region ? orb.regions[q] : orb.images[static_cast<std::size_t>(query.image)]);
                         }),
                     dataset, config.max_k, &row);
        row.vocabulary = orb_vocabulary.description;
        row.index = "ball tree over the bags (L2)";
      } else if (!descriptor_set) {
        std::shared_ptr<const Vocabulary> vocabulary;
        if (tree) {
          orb_vocabulary.Get([&](std::string* description) { return DatasetVocabulary(d, orb, config.threads, description); });
          vocabulary = orb_vocabulary.vocabulary;
        }
        std::unique_ptr<PlaceIndex> index = MakeRunIndex(index_config, vocabulary);
        row.index = index->Description();
        ScoreQueries(RunRetrievalQueries(index.get(), dataset, orb), dataset, config.max_k, &row);
        row.vocabulary = vocabulary ? orb_vocabulary.description : kNoVocabulary;
      } else if (!tree) {
        // hashbow and hbst are built for 256-bit descriptors and say so.
        row.status = "unsupported";
        row.error = width == 0 ? "no descriptors"
                    : IsBinary(kind)
                        ? m.method + " indexes 256-bit binary descriptors (Descriptor256); " + f.name + " gives " + DescribeKind(kind, width)
                        : "HBST/HashBoW on float descriptors: " + m.method + " indexes 256-bit binary descriptors; " + f.name + " gives " +
                              DescribeKind(kind, width);
      } else {
        const DescriptorVocabulary& vocabulary = set_vocabulary.Get(
            [&](std::string* description) { return DatasetDescriptorVocabulary(d, sets, kind, width, description); });
        if (ball_tree) {
          ScoreQueries(RunBallTreeQueries(
                           dataset, [&](std::size_t i) { return vocabulary.Transform(sets.images[i]); },
                           [&](std::size_t q) {
                             const RetrievalQuery& query = dataset.queries[q];
                             return vocabulary.Transform(query.has_region ? sets.regions[q] : sets.images[static_cast<std::size_t>(query.image)]);
                           }),
                       dataset, config.max_k, &row);
          row.index = "ball tree over the bags (L2)";
        } else {
          ScoreQueries(RunDescriptorRetrievalQueries(vocabulary, dataset, sets), dataset, config.max_k, &row);
          row.index = "descriptor vocabulary + inverted index (" + ToString(vocabulary.scoring()) + ")";
        }
        row.vocabulary = set_vocabulary.description;
      }
    } catch (const Error& e) {
      if (err) *err << "error: " << d.name << " / " << f.name << " / " << m.name << ": " << e.what() << "\n";
      row = NamedRow(m, f, d, "error", e.what());
    }
    row.method = m.name;
    row.features = f.name;
    row.dataset = d.name;
    row.images = static_cast<int>(dataset.images.size());
    row.map_definition = BenchmarkApDefinition(dataset.type);
    row.extract_ms_per_image = extract_ms_per_image;
    if (err && row.status == "ok") {
      *err << "  top-1 " << FormatNumber("%.1f", row.scores.top1_percent) << " %, R@5 " << FormatNumber("%.3f", row.scores.RecallAt(5))
           << ", mAP " << FormatNumber("%.3f", row.map()) << ", add " << FormatNumber("%.0f", row.add_ms) << " ms, query "
           << FormatNumber("%.0f", row.query_ms) << " ms, extract " << FormatNumber("%.1f", extract_ms_per_image) << " ms/image\n";
    }
    rows.push_back(row);
  }
  return rows;
}

std::vector<BenchmarkRow> BenchmarkGroupRows(const BenchmarkConfig& config, const BenchmarkGroup& group, const std::string& status,
                                             const std::string& error) {
  std::vector<BenchmarkRow> rows;
  for (const BenchmarkMethod& m : config.methods)
    rows.push_back(NamedRow(m, config.features.at(group.features), config.datasets.at(group.dataset), status, error));
  return rows;
}

std::vector<BenchmarkRow> RunBenchmarkGroup(const BenchmarkConfig& config, const std::vector<RunConfig>& method_configs,
                                            const BenchmarkGroup& group, BenchmarkLog* log) {
  const BenchmarkDataset& d = config.datasets.at(group.dataset);
  RetrievalDataset dataset;
  try {
    dataset = ReadBenchmarkDataset(d);
  } catch (const Error& e) {
    if (log) log->cell += config.methods.size();
    return BenchmarkGroupRows(config, group, "error", e.what());
  }
  return RunBenchmarkFeatures(config, method_configs, d, dataset, config.features.at(group.features), log);
}

void WriteBenchmarkOutputs(const std::string& out, const std::vector<BenchmarkRow>& rows) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw IoError(out + ": cannot create the output folder: " + ec.message());
  internal::WriteFileAtomically(out + "/benchmark.csv", BenchmarkCsv(rows));
  internal::WriteFileAtomically(out + "/benchmark.md", BenchmarkMarkdown(rows));
  internal::WriteFileAtomically(out + "/recall_at_k.csv", RecallAtKCsv(rows));
  WriteRecallAtKPlot(out + "/recall_at_k.png", rows);
  WriteTimeVsAccuracyPlot(out + "/time_vs_accuracy.png", rows);
}

std::vector<BenchmarkRow> RunBenchmarkJob(const std::string& config_path, const std::string& out, std::ostream* log_stream) {
  const BenchmarkConfig config = LoadBenchmarkConfig(config_path);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);  // before the work: a folder that cannot be made fails now
  if (ec) throw IoError(out + ": cannot create the output folder: " + ec.message());
  const std::vector<RunConfig> method_configs = BenchmarkMethodConfigs(config, config_path);
  BenchmarkLog log;
  log.out = log_stream;
  log.cells = config.datasets.size() * config.features.size() * config.methods.size();
  std::vector<BenchmarkRow> rows;
  // RunBenchmarkGroup's work, but each dataset read once for all its features entries.
  for (std::size_t di = 0; di < config.datasets.size(); ++di) {
    const BenchmarkDataset& d = config.datasets[di];
    if (log_stream) *log_stream << "dataset " << d.name << " (" << d.type << ")\n";
    RetrievalDataset dataset;
    try {
      dataset = ReadBenchmarkDataset(d);
    } catch (const Error& e) {
      if (log_stream) *log_stream << "error: dataset " << d.name << ": " << e.what() << "\n";
      for (std::size_t fi = 0; fi < config.features.size(); ++fi) {
        for (BenchmarkRow& row : BenchmarkGroupRows(config, {di, fi}, "error", e.what())) rows.push_back(std::move(row));
        log.cell += config.methods.size();
      }
      continue;
    }
    if (log_stream) {
      for (const std::string& w : dataset.warnings) *log_stream << "warning: " << d.name << ": " << w << "\n";
      *log_stream << "  " << dataset.images.size() << " images, " << dataset.queries.size() << " queries\n";
    }
    for (const BenchmarkFeatures& f : config.features)
      for (BenchmarkRow& row : RunBenchmarkFeatures(config, method_configs, d, dataset, f, &log)) rows.push_back(std::move(row));
  }
  WriteBenchmarkOutputs(out, rows);
  return rows;
}

}  // namespace loopdetect::cli
