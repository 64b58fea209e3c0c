// What `loopdetect gt compare` prints and writes: a text summary and gt_compare.json.
#pragma once

#include <iosfwd>
#include <string>

#include "loopdetect/ground_truth_compare.h"

namespace loopdetect::cli {

struct GtCompareSources {
  std::string positions;  // poses or New College coordinates file
  std::string times;      // times file, empty for synthetic times
  std::string pairs;      // published pair list
};

void PrintGroundTruthComparison(std::ostream& out, const GtCompareSources& sources, const GroundTruthComparison& c);

std::string GroundTruthComparisonJson(const GtCompareSources& sources, const GroundTruthComparison& c);

}  // namespace loopdetect::cli
