// loopdetect bench index: add / query time and memory per frame of every place-index method.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tools/common_run_options.h"

namespace loopdetect::cli {

struct IndexBenchArgs {
  CommonRunArguments common;  // --vocab: the vocabulary of the vocabulary_tree method
  int max_frames = 0;
  int queries = 100;
  std::vector<int> sizes = {1000, 5000, 20000};
  std::vector<std::string> methods = {"vocabulary_tree", "hashbow", "hbst"};
  int flip_bits = 8;  // bits flipped per descriptor in every reuse of a frame
  std::uint64_t seed = 0;
};

int RunIndexBench(const IndexBenchArgs& args);

}  // namespace loopdetect::cli
