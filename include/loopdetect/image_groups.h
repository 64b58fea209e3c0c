// Ground truth of image-retrieval benchmarks: which images show the same object (UKBench).
#pragma once

#include <string>
#include <vector>

namespace loopdetect {

struct ImageGroup {
  std::string image;  // file name, relative to the benchmark's image folder
  int group = 0;      // images with the same group show the same object
  int line = 0;       // 1-based line in the file, for messages
};

// Tab-separated "image<TAB>group" rows (UKBench groups.tsv), in file order; a first line whose
// group field is not an integer is a header ("image<TAB>group_id") and skipped; blank and '#'
// lines are skipped. FormatError "<file>:<line>: ..." for a row without exactly two fields, a
// group that is not an integer, an image listed twice, or a file without rows; IoError when the
// file cannot be read.
std::vector<ImageGroup> ReadImageGroups(const std::string& path);

}  // namespace loopdetect
