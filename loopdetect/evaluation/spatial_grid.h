// Uniform 3-D grid over frame positions: the frames within a radius of a point are found by
// visiting the 27 cells around it instead of every frame.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace loopdetect::internal {

class SpatialGrid {
 public:
  // `cell_size` > 0, in the units of the positions (metres); use the search radius.
  explicit SpatialGrid(double cell_size) : cell_size_(cell_size) {}

  // Items must be added in increasing id order (ids stay sorted inside each cell).
  void Add(int id, const Eigen::Vector3d& position);

  // Calls visit(cell_ids) for the sorted id list of each non-empty cell within one cell of
  // `position` in every axis: it holds every item within cell_size of `position`.
  template <typename Visit>
  void ForEachNeighbourCell(const Eigen::Vector3d& position, Visit&& visit) const {
    const Key c = KeyOf(position);
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(Key{c.x + dx, c.y + dy, c.z + dz});
          if (it != cells_.end()) visit(it->second);
        }
      }
    }
  }

 private:
  struct Key {
    std::int64_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9E3779B97F4A7C15ull;
      h ^= static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
      h ^= static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
      return static_cast<std::size_t>(h);
    }
  };

  Key KeyOf(const Eigen::Vector3d& p) const;

  double cell_size_;
  std::unordered_map<Key, std::vector<int>, KeyHash> cells_;
};

}  // namespace loopdetect::internal
