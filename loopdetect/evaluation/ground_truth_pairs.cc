// Ground truth from published pair lists ("row col" per line, 0-based).
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"
#include "loopdetect/ground_truth.h"

namespace loopdetect {

std::vector<std::pair<int, int>> LoadGroundTruthPairs(const std::string& path) {
  std::vector<std::pair<int, int>> pairs;
  for (const internal::TextRow& row : internal::ReadTextRows(path, ' ')) {
    if (row.fields.size() != 2) {
      throw FormatError(internal::AtLine(path, row.line, "expected 'row col' (two frame numbers), found " +
                                                             std::to_string(row.fields.size()) + " field(s)"));
    }
    int v[2];
    for (int k = 0; k < 2; ++k) {
      if (!internal::ParseInt(row.fields[static_cast<std::size_t>(k)], &v[k]) || v[k] < 0) {
        throw FormatError(internal::AtLine(path, row.line, "'" + row.fields[static_cast<std::size_t>(k)] +
                                                               "' is not a frame number (an integer >= 0)"));
      }
    }
    if (v[0] != v[1]) pairs.emplace_back(std::max(v[0], v[1]), std::min(v[0], v[1]));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

GroundTruth GroundTruth::FromPairs(const std::vector<std::pair<int, int>>& pairs, int num_frames) {
  if (num_frames < 0) throw InvalidArgumentError("ground truth: num_frames must be >= 0 (got " + std::to_string(num_frames) + ")");
  GroundTruth gt;
  gt.source_ = Source::kPairs;
  gt.num_frames_ = num_frames;
  gt.earlier_partners_.resize(static_cast<std::size_t>(num_frames));
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto [a, b] = pairs[k];
    for (int f : {a, b}) {
      if (f < 0 || f >= num_frames) {
        throw InvalidArgumentError("ground truth: pair " + std::to_string(k) + " (" + std::to_string(a) + ", " +
                                   std::to_string(b) + ") names frame " + std::to_string(f) + ", outside 0.." +
                                   std::to_string(num_frames - 1));
      }
    }
    if (a != b) gt.earlier_partners_[static_cast<std::size_t>(std::max(a, b))].push_back(std::min(a, b));
  }
  gt.has_true_loop_.assign(static_cast<std::size_t>(num_frames), 0);
  for (std::size_t i = 0; i < gt.earlier_partners_.size(); ++i) {
    std::vector<int>& partners = gt.earlier_partners_[i];
    std::sort(partners.begin(), partners.end());
    partners.erase(std::unique(partners.begin(), partners.end()), partners.end());
    gt.has_true_loop_[i] = !partners.empty();
    gt.num_loop_frames_ += !partners.empty();
  }
  return gt;
}

GroundTruth GroundTruth::FromPairs(const std::vector<std::pair<int, int>>& pairs, const std::vector<Frame>& frames,
                                   double min_gap_s) {
  if (!(min_gap_s >= 0.0) || !std::isfinite(min_gap_s)) {
    throw InvalidArgumentError("ground truth: min_gap_s must be >= 0 s (got " + internal::FormatNumber(min_gap_s) + ")");
  }
  std::unordered_map<int, int> position_of;  // Frame::index -> position in `frames`
  std::vector<double> times;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (!std::isfinite(frames[k].timestamp_s)) {
      throw InvalidArgumentError("ground truth: frame " + std::to_string(k) + " (" + frames[k].image_path + ") has time " +
                                 internal::FormatNumber(frames[k].timestamp_s));
    }
    const auto [it, inserted] = position_of.emplace(frames[k].index, static_cast<int>(k));
    if (!inserted) {
      throw InvalidArgumentError("ground truth: frames " + std::to_string(it->second) + " and " + std::to_string(k) +
                                 " have the same dataset index " + std::to_string(frames[k].index));
    }
    times.push_back(frames[k].timestamp_s);
  }
  std::vector<std::pair<int, int>> mapped;
  for (const auto& [a, b] : pairs) {
    const auto ia = position_of.find(a), ib = position_of.find(b);
    if (ia != position_of.end() && ib != position_of.end() && ia->second != ib->second) {
      mapped.emplace_back(ia->second, ib->second);
    }
  }
  GroundTruth gt = FromPairs(mapped, static_cast<int>(frames.size()));
  gt.times_s_ = std::move(times);
  gt.pair_min_gap_s_ = min_gap_s;
  // Listed pairs too close in time are not eligible, hence not true loops.
  gt.num_loop_frames_ = 0;
  for (std::size_t i = 0; i < gt.earlier_partners_.size(); ++i) {
    std::vector<int>& partners = gt.earlier_partners_[i];
    partners.erase(std::remove_if(partners.begin(), partners.end(),
                                  [&](int j) { return !gt.PairEligible(static_cast<int>(i), j); }),
                   partners.end());
    gt.has_true_loop_[i] = !partners.empty();
    gt.num_loop_frames_ += !partners.empty();
  }
  return gt;
}

}  // namespace loopdetect
