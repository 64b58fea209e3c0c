// The work of `loopdetect run` as a function, so that the CLI and the Python module
// (loopdetect.run) run the same code and write the same files.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "loopdetect/config.h"
#include "loopdetect/loop_detector.h"
#include "tools/run_outputs.h"

namespace loopdetect::cli {

struct RunRequest {
  std::string config;                  // YAML configuration file
  std::vector<std::string> overrides;  // "key=value", applied after the file (CommonOverrides)
  std::string out;                     // output folder (created)
  std::string cache;                   // feature / vocabulary cache folder; empty = none
  int checkpoint_every = 0;            // frames between checkpoints; 0 = none
  bool resume = false;                 // continue from OUT/checkpoint.ldck
  bool compact_checkpoints = false;    // checkpoints without features (resume re-extracts or reads the cache)
};

struct RunResult {
  RunConfig config;                      // as used (file + overrides)
  std::vector<DetectionResult> results;  // one per frame, as in loops.csv
  RunOutputs outputs;                    // metrics (when ground truth exists), stage timing
  double wall_s = 0.0;                   // detection time, seconds (without writing the outputs)
};

// Replays the configuration's dataset through the detector and writes every output file of
// `loopdetect run` into request.out; with `summary` also prints the run summary there. Progress
// and notes go to stderr (LOOPDETECT_NO_PROGRESS=1 silences the bars).
RunResult RunSequence(const RunRequest& request, std::ostream* summary);

}  // namespace loopdetect::cli
