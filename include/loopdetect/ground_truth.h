// Which frame pairs are real loop closures: derived from positions and times, or taken from a
// published pair list. Frames are numbered by their position in the frame list given at
// construction (Dataset::frames(): 0 .. size()-1), the numbering detections use.
//
// Pose-derived contract: a pair (i, j), j < i, is eligible when
//   t_i - t_j >= min_gap_s  AND  path length travelled from j to i >= min_travel_m,
// and it is a true loop when it is eligible AND |p_i - p_j| <= radius_m. The path length is the
// sum of the distances between consecutive frames that have a position. A frame without a
// position is in no eligible pair, so it is never part of a true loop and a detection involving
// it is ignored. Pairs are unordered: (i, j) and (j, i) name the same pair, the later frame
// being the query; (i, i) is never eligible.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "loopdetect/dataset.h"

namespace loopdetect {

struct GroundTruthOptions {
  // Largest distance between the two positions of a true loop, metres.
  double radius_m = 4.0;
  // Smallest time between the two frames of an eligible pair, seconds.
  double min_gap_s = 10.0;
  // Smallest path length travelled between the two frames of an eligible pair, metres (a camera
  // standing still for minutes closes no loop).
  double min_travel_m = 25.0;

  void Check() const;  // InvalidArgumentError listing every bad field
};

// Reads a pair list: one "row col" pair of 0-based frame numbers per line, '#' comment lines
// (the format of ../shared/data/gt/literature_pairs/*.pairs.txt). Either triangle is accepted:
// each pair is returned as (later, earlier) = (max, min), sorted and without duplicates; (i, i)
// entries are dropped. FormatError "<file>:<line>: ..." for anything but two integers >= 0.
std::vector<std::pair<int, int>> LoadGroundTruthPairs(const std::string& path);

class GroundTruth {
 public:
  GroundTruth() = default;

  // From the frames' positions and times (see the contract above). InvalidArgumentError when
  // times are not finite and non-decreasing, or positions of frames that have one are not finite.
  // Building costs O(n) plus the neighbours within radius_m of each frame (uniform grid).
  static GroundTruth FromPositions(const std::vector<Frame>& frames, const GroundTruthOptions& options);

  // From a pair list over frames 0 .. num_frames-1: a true loop is a listed pair (either order);
  // every pair of two different frames is eligible. InvalidArgumentError when a pair names a
  // frame >= num_frames or < 0.
  static GroundTruth FromPairs(const std::vector<std::pair<int, int>>& pairs, int num_frames);

  // From a pair list over the dataset's own frame numbers (Frame::index: what published matrices
  // count, whatever start / stride / side filter selected `frames`). Listed pairs between frames
  // not in `frames` are dropped. Eligible: two different frames whose times are at least
  // min_gap_s apart; a true loop is a listed pair that is eligible.
  static GroundTruth FromPairs(const std::vector<std::pair<int, int>>& pairs, const std::vector<Frame>& frames,
                               double min_gap_s = 0.0);

  int num_frames() const { return num_frames_; }
  // InvalidArgumentError when i or j is outside 0 .. num_frames()-1.
  bool IsEligible(int i, int j) const;
  bool IsTrueLoop(int i, int j) const;
  // Whether frame i closes a true loop with some earlier frame. Precomputed, O(1).
  bool HasTrueLoop(int i) const;
  // Number of frames i with HasTrueLoop(i).
  int num_loop_frames() const { return num_loop_frames_; }
  // Earlier frames j with IsTrueLoop(i, j), ascending.
  std::vector<int> TrueLoopsOf(int i) const;
  // |p_i - p_j|, metres, when the ground truth comes from positions and both frames have one;
  // nullopt otherwise (a pair list holds no positions). InvalidArgumentError as IsEligible.
  std::optional<double> Distance(int i, int j) const;

 private:
  struct PoseData;  // positions, times, cumulative path length, spatial grid
  enum class Source { kNone, kPositions, kPairs };

  void CheckFrame(int i, const char* what) const;
  bool PairEligible(int later, int earlier) const;

  Source source_ = Source::kNone;
  int num_frames_ = 0;
  int num_loop_frames_ = 0;
  std::vector<char> has_true_loop_;
  GroundTruthOptions options_;
  std::shared_ptr<const PoseData> poses_;          // kPositions
  std::vector<std::vector<int>> earlier_partners_;  // kPairs: per frame, sorted earlier frames
  std::vector<double> times_s_;                     // kPairs built from frames; empty otherwise
  double pair_min_gap_s_ = 0.0;                     // kPairs built from frames
};

}  // namespace loopdetect
