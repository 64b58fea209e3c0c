// Exact k-nearest-neighbour retrieval over bag-of-words histograms with a ball tree: a metric
// tree whose every node is a ball around one of its own frames, searched best-first. The
// distance is the L2 distance of L2-normalised bags, so the ranking is that of
// ScoringType::kL2 over every frame (frames sharing no word with the query included, at score
// 0). It is the alternative to the inverted index (database.h, descriptor_vocabulary.h's
// DescriptorDatabase) that the Super-BoW seed uses (a BallTree over the histograms);
// `loopdetect benchmark` reports both.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "loopdetect/bow_vector.h"
#include "loopdetect/database.h"

namespace loopdetect {

struct BowBallTreeOptions {
  // Frames per leaf at most (>= 1): smaller leaves prune finer and cost more nodes.
  int leaf_size = 16;

  void Check() const;  // InvalidArgumentError listing every bad field
};

// What one query cost: distances computed (frames and ball centres) and nodes opened.
struct BallTreeQueryStats {
  std::size_t distances = 0;
  std::size_t nodes_visited = 0;
};

class BowBallTree {
 public:
  // Frame i is bows[i] (any normalisation: the tree keeps L2-normalised copies). Deterministic:
  // a node's centre is the member nearest its members' mean, split between the member farthest
  // from the centre and the member farthest from that one.
  explicit BowBallTree(const std::vector<BowVector>& bows, const BowBallTreeOptions& options = {});

  // The k frames with id <= max_frame (-1: every frame) nearest to `query`, best first (fewer when
  // there are fewer), with score = Score(kL2) of the L2-normalised bags (1 = identical, 0 = no
  // common word); ties: lower frame id first. Exactly the brute-force ranking. k >= 0. The
  // frame limit lets one tree over a whole sequence answer each query against its past.
  std::vector<QueryResult> Query(const BowVector& query, int k, std::int64_t max_frame = -1, BallTreeQueryStats* stats = nullptr) const;

  std::size_t size() const { return bows_.size(); }
  std::size_t num_nodes() const { return nodes_.size(); }

 private:
  struct Node {
    std::uint32_t centre = 0;       // frame at the centre of the ball
    double radius = 0.0;            // largest distance from the centre to a member
    std::uint32_t begin = 0, end = 0;  // members: order_[begin, end)
    std::int32_t left = -1, right = -1;  // children (-1: a leaf)
  };
  std::vector<BowVector> bows_;        // L2-normalised
  std::vector<std::uint32_t> order_;   // frames, each node's members contiguous
  std::vector<Node> nodes_;            // node 0 is the root
};

}  // namespace loopdetect
