// The options that `run`, `sweep` and `bench detector` share: the configuration file and the
// overrides of its dataset, vocabulary and any other key.
#pragma once

#include <string>
#include <vector>

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace loopdetect::cli {

struct CommonRunArguments {
  std::string config;             // --config
  std::string dataset_root;       // --dataset-root: dataset.root
  std::string sequence;           // --sequence: dataset.sequence
  std::string vocabulary;         // --vocab: vocabulary.file (bench detector: the file it loads)
  std::vector<std::string> sets;  // --set key=value, repeatable
};

// The options' help, where a command words it its own way.
struct CommonRunOptionsHelp {
  const char* config = "YAML configuration";
  const char* sequence = "Overrides dataset.sequence";
  const char* vocab = "Overrides vocabulary.file";
  const char* set = "Overrides any key (repeatable)";
};

// Adds --config (required, an existing file), --dataset-root, --sequence, --vocab and --set, in
// that order, storing into *args. Returns the --vocab option (`bench detector` requires it).
CLI::Option* AddCommonRunOptions(CLI::App& app, CommonRunArguments* args, const CommonRunOptionsHelp& help = {});

// Appends "dataset.root=..." and "dataset.sequence=..." for --dataset-root and --sequence, those
// given, in that order.
void AppendDatasetOverrides(const CommonRunArguments& args, std::vector<std::string>* overrides);

// The configuration overrides of `run` and `sweep`: AppendDatasetOverrides, "vocabulary.file=..."
// for --vocab, then every --set (so that a --set of the same key wins).
std::vector<std::string> CommonOverrides(const CommonRunArguments& args);

}  // namespace loopdetect::cli
