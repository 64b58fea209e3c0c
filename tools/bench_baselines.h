// Baselines the benchmark measures beside our code in the same run, so that results are read
// as ratios on a noisy machine. They mimic how DBoW2 does each job; they are not used elsewhere.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "loopdetect/descriptor.h"
#include "loopdetect/vocabulary.h"

namespace loopdetect::bench {

// DBoW2-style tree: one heap object per node holding a std::vector of child ids and its
// descriptor in a separately allocated buffer (as cv::Mat rows are), words in a std::map.
class PointerTreeVocabulary {
 public:
  explicit PointerTreeVocabulary(const Vocabulary& v);
  std::map<WordId, double> Transform(const std::vector<Descriptor256>& descriptors) const;

 private:
  struct Node {
    std::vector<std::uint32_t> children;
    std::unique_ptr<std::uint8_t[]> descriptor;
    WordId word = kNoWord;
    double weight = 0.0;
  };
  std::vector<std::unique_ptr<Node>> nodes_;
};

// DBoW2's loadFromTextFile way: std::getline + std::stringstream >> per field. Returns the number
// of nodes read (the parse result is discarded: only the time matters).
std::size_t ParseOrbVocWithStreams(const std::string& path);

// Reads the file's bytes into memory (the I/O floor of any loader).
std::size_t ReadAllBytes(const std::string& path);

}  // namespace loopdetect::bench
