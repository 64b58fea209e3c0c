#include "loopdetect/bow_ball_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <string>

#include "loopdetect/errors.h"
#include "loopdetect/scoring.h"

namespace loopdetect {
namespace {

// Dot product of two bags, summed over common words in ascending word order (as Score sums).
double Dot(const BowVector& a, const BowVector& b) {
  double s = 0.0;
  auto ia = a.entries.begin(), ib = b.entries.begin();
  while (ia != a.entries.end() && ib != b.entries.end()) {
    if (ia->word < ib->word) {
      ++ia;
    } else if (ib->word < ia->word) {
      ++ib;
    } else {
      s += ia->weight * ib->weight;
      ++ia;
      ++ib;
    }
  }
  return s;
}

double SquaredNorm(const BowVector& v) {
  double n = 0.0;
  for (const BowEntry& e : v.entries) n += e.weight * e.weight;
  return n;
}

// L2 distance of two bags of norm 1 (or 0: an empty bag is at distance 1 from every bag).
double Distance(const BowVector& a, const BowVector& b) {
  return std::sqrt(std::max(0.0, SquaredNorm(a) + SquaredNorm(b) - 2.0 * Dot(a, b)));
}

}  // namespace

void BowBallTreeOptions::Check() const {
  if (leaf_size < 1) throw InvalidArgumentError("BowBallTreeOptions: leaf_size must be >= 1 (got " + std::to_string(leaf_size) + ")");
}

BowBallTree::BowBallTree(const std::vector<BowVector>& bows, const BowBallTreeOptions& options) : bows_(bows) {
  options.Check();
  WordId max_word = 0;
  for (BowVector& b : bows_) {
    Normalize(NormType::kL2, &b);
    if (!b.empty()) max_word = std::max(max_word, b.entries.back().word);
  }
  order_.resize(bows_.size());
  for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<std::uint32_t>(i);
  if (bows_.empty()) return;
  std::vector<double> mean(static_cast<std::size_t>(max_word) + 1, 0.0);
  std::vector<WordId> touched;
  std::vector<std::int32_t> pending{0};
  nodes_.push_back({0, 0.0, 0, static_cast<std::uint32_t>(order_.size()), -1, -1});
  std::vector<double> to_a;
  while (!pending.empty()) {
    const std::int32_t id = pending.back();
    pending.pop_back();
    const std::uint32_t begin = nodes_[static_cast<std::size_t>(id)].begin, end = nodes_[static_cast<std::size_t>(id)].end;
    const auto n = static_cast<double>(end - begin);
    // Centre: the member nearest the members' mean (|m - mean|^2 = |m|^2 - 2 m.mean + const).
    touched.clear();
    for (std::uint32_t i = begin; i < end; ++i)
      for (const BowEntry& e : bows_[order_[i]].entries) {
        if (mean[e.word] == 0.0) touched.push_back(e.word);
        mean[e.word] += e.weight / n;
        if (mean[e.word] == 0.0) mean[e.word] = 1e-300;  // keep it marked as touched
      }
    std::uint32_t centre = order_[begin];
    double best = std::numeric_limits<double>::infinity();
    for (std::uint32_t i = begin; i < end; ++i) {
      const BowVector& m = bows_[order_[i]];
      double dot = 0.0;
      for (const BowEntry& e : m.entries) dot += e.weight * mean[e.word];
      const double d = SquaredNorm(m) - 2.0 * dot;
      if (d < best) {
        best = d;
        centre = order_[i];
      }
    }
    for (WordId w : touched) mean[w] = 0.0;
    double radius = 0.0;
    std::uint32_t a = centre;
    for (std::uint32_t i = begin; i < end; ++i) {
      const double d = Distance(bows_[centre], bows_[order_[i]]);
      if (d > radius) {
        radius = d;
        a = order_[i];
      }
    }
    Node& node = nodes_[static_cast<std::size_t>(id)];
    node.centre = centre;
    node.radius = radius;
    if (end - begin <= static_cast<std::uint32_t>(options.leaf_size) || radius == 0.0) continue;  // a leaf
    // Split between a (farthest from the centre) and b (farthest from a): members nearer a go left.
    to_a.assign(end - begin, 0.0);
    std::uint32_t b = a;
    double farthest = -1.0;
    for (std::uint32_t i = begin; i < end; ++i) {
      to_a[i - begin] = Distance(bows_[a], bows_[order_[i]]);
      if (to_a[i - begin] > farthest) {
        farthest = to_a[i - begin];
        b = order_[i];
      }
    }
    std::vector<char> left(end - begin, 0);
    for (std::uint32_t i = begin; i < end; ++i) left[i - begin] = to_a[i - begin] <= Distance(bows_[b], bows_[order_[i]]) ? 1 : 0;
    std::vector<std::uint32_t> members(order_.begin() + begin, order_.begin() + end);
    std::uint32_t at = begin;
    for (std::size_t i = 0; i < members.size(); ++i)
      if (left[i]) order_[at++] = members[i];
    const std::uint32_t middle = at;
    for (std::size_t i = 0; i < members.size(); ++i)
      if (!left[i]) order_[at++] = members[i];
    if (middle == begin || middle == end) continue;  // cannot split (all at one distance): a leaf
    const auto l = static_cast<std::int32_t>(nodes_.size());
    nodes_.push_back({0, 0.0, begin, middle, -1, -1});
    nodes_.push_back({0, 0.0, middle, end, -1, -1});
    nodes_[static_cast<std::size_t>(id)].left = l;
    nodes_[static_cast<std::size_t>(id)].right = l + 1;
    pending.push_back(l);
    pending.push_back(l + 1);
  }
}

std::vector<QueryResult> BowBallTree::Query(const BowVector& query, int k, std::int64_t max_frame, BallTreeQueryStats* stats) const {
  if (k < 0) throw InvalidArgumentError("BowBallTree::Query: k must be >= 0 (got " + std::to_string(k) + ")");
  BallTreeQueryStats local;
  BallTreeQueryStats& st = stats ? *stats : local;
  st = {};
  const std::size_t eligible =
      max_frame < 0 ? bows_.size() : std::min(bows_.size(), static_cast<std::size_t>(max_frame) + 1);
  const std::size_t want = std::min(static_cast<std::size_t>(k), eligible);
  if (want == 0) return {};
  BowVector q = query;
  Normalize(NormType::kL2, &q);
  // The k best so far as (score, frame); the worst on top. Scores come from Score (the exact
  // ranking); distances only bound what a ball can still hold.
  const auto better = [](const QueryResult& x, const QueryResult& y) { return x.score > y.score || (x.score == y.score && x.frame < y.frame); };
  std::priority_queue<QueryResult, std::vector<QueryResult>, decltype(better)> best(better);  // top: the worst kept
  const auto offer = [&](std::uint32_t frame) {
    if (frame >= eligible) return;
    const QueryResult r{static_cast<FrameId>(frame), Score(ScoringType::kL2, q, bows_[frame])};
    if (best.size() < want) {
      best.push(r);
    } else if (better(r, best.top())) {
      best.pop();
      best.push(r);
    }
  };
  // Highest score a member of a ball can have: its distance is at least d(q, centre) - radius,
  // and score = 1 - sqrt(1 - s) with |q - m|^2 = 2 - 2 s for bags of norm 1. The slack keeps
  // rounding from pruning a ball that holds a tie.
  const auto bound = [&](double centre_distance, double radius) {
    const double lower = std::max(0.0, centre_distance - radius);
    const double s = 1.0 - 0.5 * lower * lower;
    return (s >= 1.0 ? 1.0 : 1.0 - std::sqrt(std::max(0.0, 1.0 - s))) + 1e-9;
  };
  using Entry = std::pair<double, std::int32_t>;  // (score bound, node), best bound first
  std::priority_queue<Entry> open;
  const auto push = [&](std::int32_t id) {
    const Node& node = nodes_[static_cast<std::size_t>(id)];
    ++st.distances;
    open.push({bound(Distance(q, bows_[node.centre]), node.radius), id});
  };
  push(0);
  while (!open.empty()) {
    const auto [upper, id] = open.top();
    open.pop();
    if (best.size() == want && upper < best.top().score) break;  // no ball left can beat the k-th
    ++st.nodes_visited;
    const Node& node = nodes_[static_cast<std::size_t>(id)];
    if (node.left < 0) {
      for (std::uint32_t i = node.begin; i < node.end; ++i) offer(order_[i]);
      st.distances += node.end - node.begin;
    } else {
      push(node.left);
      push(node.right);
    }
  }
  std::vector<QueryResult> out;
  while (!best.empty()) {
    out.push_back(best.top());
    best.pop();
  }
  std::reverse(out.begin(), out.end());
  return out;
}

}  // namespace loopdetect
