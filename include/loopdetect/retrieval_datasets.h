// Image-retrieval and place-recognition benchmarks in their published layouts, read into one
// structure: the images, the queries (with the query region when the benchmark has one) and,
// per query, the images that count as correct (relevant) and those that count as neither
// (junk: skipped in the ranking before any score is computed, as Oxford's compute_ap does).
//
// Layouts read:
//  groups     IMAGES/ + groups.tsv ("image<TAB>group", see image_groups.h): every image queries,
//             relevant = the other images of its group
//  ukbench    IMAGES/ukbench00000.jpg ...: group of image N = floor(N / 4); every image queries
//  holidays   IMAGES/NNNNxx.jpg (INRIA Holidays): group = the first four digits, the query of a
//             group is its xx == 00 image, relevant = the group's other images
//  oxford     IMAGES/<name>.jpg (any depth: Paris keeps one folder per landmark) + GT/ with
//             <query>_query.txt ("<image> x1 y1 x2 y2"; Oxford writes the image as
//             "oxc1_<name>"), <query>_good.txt, _ok.txt, _junk.txt (one image name per line);
//             relevant = good + ok, junk = junk (Oxford 5k and Paris 6k)
//  sequence   a Dataset with positions (KITTI layout): a query is a frame that closes a true
//             loop, its database the frames older than the dislocal window, relevant = its true
//             loops (GroundTruth), junk = database frames in no eligible pair with it
// In groups, ukbench and holidays the query image is in its own junk set: it is in the
// database (it is one of the benchmark's images) but is neither right nor wrong as an answer.
#pragma once

#include <string>
#include <vector>

#include "loopdetect/dataset.h"
#include "loopdetect/ground_truth.h"

namespace loopdetect {

enum class RetrievalDatasetType { kGroups, kUkbench, kHolidays, kOxford, kSequence };

// "groups", "ukbench", "holidays", "oxford" (also "paris"), "sequence" (also "kitti");
// case-insensitive. InvalidArgumentError listing the valid names otherwise.
RetrievalDatasetType ParseRetrievalDatasetType(const std::string& name);
const char* RetrievalDatasetTypeName(RetrievalDatasetType type);

// Query region of Oxford / Paris, pixels of the query image (x right, y down).
struct QueryRegion {
  double x1 = 0.0, y1 = 0.0;  // top-left corner
  double x2 = 0.0, y2 = 0.0;  // bottom-right corner
};

struct RetrievalQuery {
  std::string name;           // what reports call it (image name, or Oxford's query name)
  int image = 0;              // index into RetrievalDataset::images
  bool has_region = false;    // whether only `region` of the image is the query
  QueryRegion region;
  // The database this query searches: images 0 .. database_size - 1 (all images for every
  // type but sequence, where it is the frames older than the dislocal window).
  int database_size = 0;
  std::vector<int> relevant;  // image indices, ascending, all < database_size
  std::vector<int> junk;      // image indices, ascending, disjoint from relevant
};

struct RetrievalDataset {
  RetrievalDatasetType type = RetrievalDatasetType::kGroups;
  std::vector<std::string> images;  // paths, as openable from the working directory
  std::vector<std::string> names;   // per image: its name within the benchmark (for reports)
  std::vector<RetrievalQuery> queries;
  // Per image its group (groups, ukbench, holidays: images of a group show the same thing);
  // empty for oxford and sequence.
  std::vector<int> groups;
  // Sequence: the frame timestamps (seconds), for the incremental database; empty otherwise.
  std::vector<double> timestamps_s;
  // Things a caller may report (images of the folder that the ground truth does not use, ...).
  std::vector<std::string> warnings;
};

// groups.tsv of ReadImageGroups with images in `images_dir` (names may hold sub-folders).
// IoError "<image>: no such image (listed on <groups>:<line>)"; FormatError as ReadImageGroups.
RetrievalDataset ReadGroupsRetrieval(const std::string& images_dir, const std::string& groups_file);

// IoError for a missing folder or one without ukbench images; FormatError naming the file for a
// "ukbench*.jpg" whose number is not 5 digits, or a number listed twice (.jpg / .JPG).
RetrievalDataset ReadUkbench(const std::string& images_dir);

// FormatError naming the file for a .jpg whose name is not six digits, and naming the group for
// a group without its query image (NNNN00.jpg); IoError for a missing folder or one without images.
RetrievalDataset ReadHolidays(const std::string& images_dir);

// IoError naming the folder or file when one is missing (images folder, gt folder without any
// *_query.txt, a query's _good / _ok / _junk file); FormatError "<file>:<line>: ..." for a query
// line that is not "image x1 y1 x2 y2" with x1 <= x2 and y1 <= y2, for a query or good / ok image
// that is not among the images, and for an image that is both relevant and junk. Junk names that
// are not among the images are dropped with a warning (Paris 6k ships without 20 corrupt images).
RetrievalDataset ReadOxford(const std::string& images_dir, const std::string& gt_dir);

struct SequenceRetrievalOptions {
  // A frame's database is the frames strictly older than this many seconds, as the detector's
  // dislocal window (LoopDetectorOptions::dislocal_s).
  double dislocal_s = 2.0;
  void Check() const;  // InvalidArgumentError listing every bad field
};

// Place recognition along a sequence: queries are the frames with GroundTruth::HasTrueLoop,
// relevant their TrueLoopsOf within the database, junk the database frames that are not
// IsEligible with them (the pairs the loop metrics ignore). InvalidArgumentError when `gt`
// covers another number of frames than `dataset`.
RetrievalDataset MakeSequenceRetrieval(const Dataset& dataset, const GroundTruth& gt, const SequenceRetrievalOptions& options);

}  // namespace loopdetect
