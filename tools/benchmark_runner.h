// The work of `loopdetect benchmark`, in pieces that the CLI (tools/benchmark_command.cc) and the
// Python module (loopdetect.benchmark, and loopdetect_dask.benchmark's tasks) both call, so that a
// distributed benchmark writes the local one's bytes.
//
// The unit is a group: one dataset x one features entry, whose methods share the dataset's
// features (their extraction is what costs) and the vocabulary trained on them. A group gives one
// row per method, in the configuration's order; the rows of the groups in BenchmarkGroups' order
// are the CLI's benchmark.csv rows.
#pragma once

#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/retrieval_datasets.h"
#include "tools/benchmark_config.h"
#include "tools/benchmark_outputs.h"

namespace loopdetect::cli {

struct BenchmarkGroup {
  std::size_t dataset = 0;   // index into BenchmarkConfig::datasets
  std::size_t features = 0;  // index into BenchmarkConfig::features
};

// Every (dataset, features) pair, datasets first: the order of the rows.
std::vector<BenchmarkGroup> BenchmarkGroups(const BenchmarkConfig& config);

// Every method's index configuration, in order: a bad index.* key is the file's error (ConfigError
// of `config_path` listing every bad method), not a cell's.
std::vector<RunConfig> BenchmarkMethodConfigs(const BenchmarkConfig& config, const std::string& config_path);

// Where the CLI's progress lines go; `out` nullptr: nowhere (the Python tasks).
struct BenchmarkLog {
  std::ostream* out = nullptr;
  std::size_t cells = 0;  // cells of the whole grid, for "[i/cells]"
  std::size_t cell = 0;   // cells done so far
};

// The images and queries of a configured dataset (the error of the reader when it cannot be read).
RetrievalDataset ReadBenchmarkDataset(const BenchmarkDataset& d);

// One row per method of `f` on the read `dataset` (entry `d`): features, then the vocabulary when
// a method needs one (trained once), then each method. A failure of the features or the
// vocabulary makes error rows, a method that cannot take the features an unsupported row; only
// errors outside loopdetect::Error escape.
std::vector<BenchmarkRow> RunBenchmarkFeatures(const BenchmarkConfig& config, const std::vector<RunConfig>& method_configs,
                                               const BenchmarkDataset& d, const RetrievalDataset& dataset,
                                               const BenchmarkFeatures& f, BenchmarkLog* log);

// A group from scratch: reads its dataset (one that cannot be read gives error rows), then
// RunBenchmarkFeatures.
std::vector<BenchmarkRow> RunBenchmarkGroup(const BenchmarkConfig& config, const std::vector<RunConfig>& method_configs,
                                            const BenchmarkGroup& group, BenchmarkLog* log);

// The rows of a group that did not run: names, `status` and `error` only.
std::vector<BenchmarkRow> BenchmarkGroupRows(const BenchmarkConfig& config, const BenchmarkGroup& group, const std::string& status,
                                             const std::string& error);

// benchmark.csv, benchmark.md, recall_at_k.csv, recall_at_k.png and time_vs_accuracy.png into
// `out` (created), atomically.
void WriteBenchmarkOutputs(const std::string& out, const std::vector<BenchmarkRow>& rows);

// `loopdetect benchmark --config config_path --out out`: every group in order, then the outputs.
std::vector<BenchmarkRow> RunBenchmarkJob(const std::string& config_path, const std::string& out, std::ostream* log);

}  // namespace loopdetect::cli
