#include "loopdetect/islands.h"

#include <algorithm>

namespace loopdetect {

std::vector<Island> ComputeIslands(std::vector<QueryResult> matches, const IslandOptions& options) {
  std::vector<Island> islands;
  if (matches.empty()) return islands;
  std::sort(matches.begin(), matches.end(), [](const QueryResult& a, const QueryResult& b) { return a.frame < b.frame; });
  auto close = [&](Island&& island) {
    if (static_cast<std::int64_t>(island.last) - island.first + 1 >= options.min_matches_per_group) islands.push_back(std::move(island));
  };
  Island current;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const QueryResult& m = matches[i];
    if (i > 0 && static_cast<std::int64_t>(m.frame) - current.last < options.max_intragroup_gap) {
      current.last = m.frame;
      current.score += m.score;
      if (m.score > current.best_score) {
        current.best_score = m.score;
        current.best_frame = m.frame;
      }
      current.members.push_back(m);
      continue;
    }
    if (i > 0) close(std::move(current));
    current = Island{m.frame, m.frame, m.score, m.frame, m.score, {m}};
  }
  close(std::move(current));
  return islands;
}

const Island* BestIsland(const std::vector<Island>& islands) {
  const Island* best = nullptr;
  for (const Island& island : islands) {
    if (!best || island.score > best->score) best = &island;
  }
  return best;
}

int TemporalWindow::Update(const Island& island, FrameId query) {
  if (entries_ == 0 || static_cast<std::int64_t>(query) - last_query_ > max_query_distance_) {
    entries_ = 1;
  } else {
    const std::int64_t a1 = last_first_, a2 = last_last_, b1 = island.first, b2 = island.last;
    bool fit = (b1 <= a1 && a1 <= b2) || (a1 <= b1 && b1 <= a2);
    if (!fit) fit = std::max(a1 - b2, b1 - a2) <= max_group_distance_;
    entries_ = fit ? entries_ + 1 : 1;
  }
  last_first_ = island.first;
  last_last_ = island.last;
  last_query_ = query;
  return entries_;
}

}  // namespace loopdetect
