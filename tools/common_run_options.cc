#include "tools/common_run_options.h"

#include <CLI/CLI.hpp>

namespace loopdetect::cli {

CLI::Option* AddCommonRunOptions(CLI::App& app, CommonRunArguments* args, const CommonRunOptionsHelp& help) {
  app.add_option("--config", args->config, help.config)->required()->check(CLI::ExistingFile);
  app.add_option("--dataset-root", args->dataset_root, "Overrides dataset.root");
  app.add_option("--sequence", args->sequence, help.sequence);
  CLI::Option* vocab = app.add_option("--vocab", args->vocabulary, help.vocab);
  app.add_option("--set", args->sets, help.set);
  return vocab;
}

void AppendDatasetOverrides(const CommonRunArguments& args, std::vector<std::string>* overrides) {
  if (!args.dataset_root.empty()) overrides->push_back("dataset.root=" + args.dataset_root);
  if (!args.sequence.empty()) overrides->push_back("dataset.sequence=" + args.sequence);
}

std::vector<std::string> CommonOverrides(const CommonRunArguments& args) {
  std::vector<std::string> overrides;
  AppendDatasetOverrides(args, &overrides);
  if (!args.vocabulary.empty()) overrides.push_back("vocabulary.file=" + args.vocabulary);
  overrides.insert(overrides.end(), args.sets.begin(), args.sets.end());
  return overrides;
}

}  // namespace loopdetect::cli
