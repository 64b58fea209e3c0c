#pragma once

#include <string>
#include <vector>

namespace loopdetect::cli {

struct DetectorBenchArgs {
  std::string config;
  std::string dataset_root;
  std::string sequence;
  std::string vocabulary;
  std::vector<std::string> sets;
  int max_frames = 0;
  int queries = 200;
  std::vector<int> database_sizes = {1000, 5000, 10000, 20000};
};

// Exit code 0, or 1 when the pipelined and sequential replays decided differently.
int RunDetectorBench(const DetectorBenchArgs& args);

}  // namespace loopdetect::cli
