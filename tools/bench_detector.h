#pragma once

#include <string>
#include <vector>

#include "tools/common_run_options.h"

namespace loopdetect::cli {

struct DetectorBenchArgs {
  CommonRunArguments common;  // --vocab: the vocabulary file to load (vocabulary.file is not read)
  int max_frames = 0;
  int queries = 200;
  std::vector<int> database_sizes = {1000, 5000, 10000, 20000, 50000, 100000};
  int brute_max = 20000;   // brute-force baseline only at database sizes up to this
  bool query_only = false;  // only the query benchmark (no replays)
  std::string cache;        // --cache: features (and a trained vocabulary) from `run --cache`'s folder
  // DLoopDetector's per-frame times on the same frames (CSV with orb_ms and detect_ms columns,
  // as ../shared/data/baselines has them); empty = no comparison.
  std::string dloopdetector_times;
};

// Medians of DLoopDetector's per-frame ORB and detection times (ms) from such a CSV, and its
// number of frames. IoError / FormatError naming the file (and the line).
struct BaselineFrameTimes {
  std::size_t frames = 0;
  double orb_ms = 0.0;     // median
  double detect_ms = 0.0;  // median
};
BaselineFrameTimes ReadBaselineFrameTimes(const std::string& path);

// Exit code 0, or 1 when the pipelined and sequential replays decided differently.
int RunDetectorBench(const DetectorBenchArgs& args);

}  // namespace loopdetect::cli
