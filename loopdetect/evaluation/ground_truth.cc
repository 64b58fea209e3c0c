#include "loopdetect/ground_truth.h"

#include <algorithm>
#include <cmath>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/evaluation/spatial_grid.h"

namespace loopdetect {

struct GroundTruth::PoseData {
  explicit PoseData(double cell_size) : grid(cell_size) {}

  std::vector<char> has_position;
  std::vector<Eigen::Vector3d> positions;
  std::vector<double> times_s;
  std::vector<double> travelled_m;  // path length from frame 0 to each frame
  internal::SpatialGrid grid;       // frames with a position
};

namespace {

// Number of leading frames j < i for which t_i - t_j >= min_gap_s and the path length from j to
// i is >= min_travel_m. Times and path length never decrease along the sequence, so these j are
// a prefix 0 .. result-1 (the position condition is separate: unpositioned frames are not in
// the grid).
int EligiblePrefix(const std::vector<double>& times_s, const std::vector<double>& travelled_m, int i,
                   const GroundTruthOptions& options) {
  const std::size_t qi = static_cast<std::size_t>(i);
  int lo = 0, hi = i;
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    const std::size_t j = static_cast<std::size_t>(mid);
    if (times_s[qi] - times_s[j] >= options.min_gap_s && travelled_m[qi] - travelled_m[j] >= options.min_travel_m) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo;
}

}  // namespace

void GroundTruthOptions::Check() const {
  std::string errors;
  if (!(radius_m > 0.0) || !std::isfinite(radius_m)) {
    errors += " radius_m must be > 0 m (got " + internal::FormatNumber(radius_m) + ");";
  }
  if (!(min_gap_s >= 0.0) || !std::isfinite(min_gap_s)) {
    errors += " min_gap_s must be >= 0 s (got " + internal::FormatNumber(min_gap_s) + ");";
  }
  if (!(min_travel_m >= 0.0) || !std::isfinite(min_travel_m)) {
    errors += " min_travel_m must be >= 0 m (got " + internal::FormatNumber(min_travel_m) + ");";
  }
  if (!errors.empty()) throw InvalidArgumentError("invalid ground-truth options:" + errors);
}

GroundTruth GroundTruth::FromPositions(const std::vector<Frame>& frames, const GroundTruthOptions& options) {
  options.Check();
  const int n = static_cast<int>(frames.size());
  auto data = std::make_shared<PoseData>(options.radius_m);
  data->has_position.resize(frames.size());
  data->positions.resize(frames.size(), Eigen::Vector3d::Zero());
  data->times_s.resize(frames.size());
  data->travelled_m.resize(frames.size());
  double travelled = 0.0;
  int last_positioned = -1;
  for (int i = 0; i < n; ++i) {
    const Frame& f = frames[static_cast<std::size_t>(i)];
    if (!std::isfinite(f.timestamp_s)) {
      throw InvalidArgumentError("ground truth: frame " + std::to_string(i) + " (" + f.image_path + ") has time " +
                                 internal::FormatNumber(f.timestamp_s));
    }
    if (i > 0 && f.timestamp_s < data->times_s[static_cast<std::size_t>(i - 1)]) {
      throw InvalidArgumentError("ground truth: frame " + std::to_string(i) + " (" + f.image_path + ") at " +
                                 internal::FormatNumber(f.timestamp_s) + " s is earlier than frame " +
                                 std::to_string(i - 1) + "; times must not decrease");
    }
    if (f.has_position && !f.position.allFinite()) {
      throw InvalidArgumentError("ground truth: frame " + std::to_string(i) + " (" + f.image_path +
                                 ") has a non-finite position; mark it has_position = false instead");
    }
    data->times_s[static_cast<std::size_t>(i)] = f.timestamp_s;
    data->has_position[static_cast<std::size_t>(i)] = f.has_position;
    if (f.has_position) {
      if (last_positioned >= 0) travelled += (f.position - data->positions[static_cast<std::size_t>(last_positioned)]).norm();
      data->positions[static_cast<std::size_t>(i)] = f.position;
      data->grid.Add(i, f.position);
      last_positioned = i;
    }
    data->travelled_m[static_cast<std::size_t>(i)] = travelled;
  }

  GroundTruth gt;
  gt.source_ = Source::kPositions;
  gt.num_frames_ = n;
  gt.options_ = options;
  gt.poses_ = data;
  gt.has_true_loop_.assign(frames.size(), 0);
  for (int i = 0; i < n; ++i) {
    if (!data->has_position[static_cast<std::size_t>(i)]) continue;
    bool found = false;
    const int limit = EligiblePrefix(data->times_s, data->travelled_m, i, options);
    const Eigen::Vector3d& p = data->positions[static_cast<std::size_t>(i)];
    data->grid.ForEachNeighbourCell(p, [&](const std::vector<int>& ids) {
      if (found) return;
      for (auto it = ids.begin(); it != ids.end() && *it < limit; ++it) {
        if ((p - data->positions[static_cast<std::size_t>(*it)]).norm() <= options.radius_m) {
          found = true;
          return;
        }
      }
    });
    gt.has_true_loop_[static_cast<std::size_t>(i)] = found;
    gt.num_loop_frames_ += found;
  }
  return gt;
}

void GroundTruth::CheckFrame(int i, const char* what) const {
  if (i < 0 || i >= num_frames_) {
    throw InvalidArgumentError(std::string("ground truth: ") + what + " frame " + std::to_string(i) +
                               " is outside 0.." + std::to_string(num_frames_ - 1));
  }
}

// later > earlier, both in range.
bool GroundTruth::PairEligible(int later, int earlier) const {
  switch (source_) {
    case Source::kNone: return false;
    case Source::kPositions: {
      const PoseData& d = *poses_;
      const std::size_t i = static_cast<std::size_t>(later), j = static_cast<std::size_t>(earlier);
      return d.has_position[i] && d.has_position[j] && d.times_s[i] - d.times_s[j] >= options_.min_gap_s &&
             d.travelled_m[i] - d.travelled_m[j] >= options_.min_travel_m;
    }
    case Source::kPairs:
      if (times_s_.empty()) return true;
      return std::abs(times_s_[static_cast<std::size_t>(later)] - times_s_[static_cast<std::size_t>(earlier)]) >=
             pair_min_gap_s_;
  }
  return false;
}

bool GroundTruth::IsEligible(int i, int j) const {
  CheckFrame(i, "first");
  CheckFrame(j, "second");
  if (i == j) return false;
  return PairEligible(std::max(i, j), std::min(i, j));
}

bool GroundTruth::IsTrueLoop(int i, int j) const {
  if (!IsEligible(i, j)) return false;
  const int later = std::max(i, j), earlier = std::min(i, j);
  if (source_ == Source::kPositions) {
    const PoseData& d = *poses_;
    return (d.positions[static_cast<std::size_t>(later)] - d.positions[static_cast<std::size_t>(earlier)]).norm() <=
           options_.radius_m;
  }
  const std::vector<int>& partners = earlier_partners_[static_cast<std::size_t>(later)];
  return std::binary_search(partners.begin(), partners.end(), earlier);
}

bool GroundTruth::HasTrueLoop(int i) const {
  CheckFrame(i, "query");
  return has_true_loop_[static_cast<std::size_t>(i)] != 0;
}

std::optional<double> GroundTruth::Distance(int i, int j) const {
  CheckFrame(i, "first");
  CheckFrame(j, "second");
  if (source_ != Source::kPositions) return std::nullopt;
  const PoseData& d = *poses_;
  const std::size_t a = static_cast<std::size_t>(i), b = static_cast<std::size_t>(j);
  if (!d.has_position[a] || !d.has_position[b]) return std::nullopt;
  return (d.positions[a] - d.positions[b]).norm();
}

std::vector<int> GroundTruth::TrueLoopsOf(int i) const {
  CheckFrame(i, "query");
  if (source_ == Source::kPairs) return earlier_partners_[static_cast<std::size_t>(i)];
  std::vector<int> loops;
  const PoseData& d = *poses_;
  if (!d.has_position[static_cast<std::size_t>(i)]) return loops;
  const Eigen::Vector3d& p = d.positions[static_cast<std::size_t>(i)];
  const int limit = EligiblePrefix(d.times_s, d.travelled_m, i, options_);
  d.grid.ForEachNeighbourCell(p, [&](const std::vector<int>& ids) {
    for (auto it = ids.begin(); it != ids.end() && *it < limit; ++it) {
      if ((p - d.positions[static_cast<std::size_t>(*it)]).norm() <= options_.radius_m) {
        loops.push_back(*it);
      }
    }
  });
  std::sort(loops.begin(), loops.end());
  return loops;
}

}  // namespace loopdetect
