// loopdetect benchmark: the grid of datasets x features x place-recognition methods of a YAML
// file, scored as image retrieval (recall@K, top-1, mAP) and timed; one row per cell.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "tools/benchmark_outputs.h"
#include "tools/benchmark_runner.h"
#include "tools/commands.h"

namespace loopdetect::cli {
namespace {

struct BenchmarkArgs {
  std::string config;
  std::string out;
};

int RunBenchmark(const BenchmarkArgs& args) {
  const std::vector<BenchmarkRow> rows = RunBenchmarkJob(args.config, args.out, &std::cerr);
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
