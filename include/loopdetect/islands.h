// Temporal islands (groups of database matches close in time) and the temporal-consistency
// window, with DLoopDetector's semantics.
#pragma once

#include <cstdint>
#include <vector>

#include "loopdetect/database.h"

namespace loopdetect {

struct Island {
  FrameId first = 0;       // lowest frame id in the island
  FrameId last = 0;        // highest frame id in the island
  double score = 0.0;      // sum of the (normalised) scores of its matches
  FrameId best_frame = 0;  // the match with the highest score
  double best_score = 0.0;
  std::vector<QueryResult> members;  // its matches, frame order
};

struct IslandOptions {
  // Matches whose frame ids differ by less than this join one island (DLoopDetector: 3).
  int max_intragroup_gap = 3;
  // Islands spanning fewer frames (last - first + 1) are dropped (DLoopDetector: 1).
  int min_matches_per_group = 1;
};

// Groups `matches` (any order) into islands, in frame order.
std::vector<Island> ComputeIslands(std::vector<QueryResult> matches, const IslandOptions& options);

// The island with the highest summed score (ties: the earlier island); nullptr when empty.
const Island* BestIsland(const std::vector<Island>& islands);

// Counts how many consecutive queries matched islands that overlap or lie within
// `max_distance_between_groups` frames of each other, tolerating up to
// `max_distance_between_queries` frames between queries.
class TemporalWindow {
 public:
  TemporalWindow(int max_distance_between_groups, int max_distance_between_queries)
      : max_group_distance_(max_distance_between_groups), max_query_distance_(max_distance_between_queries) {}

  // Records that `query` matched `island`; returns the number of consistent entries so far
  // (1 = this one alone).
  int Update(const Island& island, FrameId query);
  int consistent_entries() const { return entries_; }
  void Reset() { entries_ = 0; }

  // State, for checkpoints.
  struct State {
    std::int32_t entries = 0;
    FrameId last_query = 0;
    FrameId last_first = 0;
    FrameId last_last = 0;
  };
  State state() const { return {entries_, last_query_, last_first_, last_last_}; }
  void set_state(const State& s) {
    entries_ = s.entries;
    last_query_ = s.last_query;
    last_first_ = s.last_first;
    last_last_ = s.last_last;
  }

 private:
  int max_group_distance_;
  int max_query_distance_;
  int entries_ = 0;
  FrameId last_query_ = 0;
  FrameId last_first_ = 0;
  FrameId last_last_ = 0;
};

}  // namespace loopdetect
