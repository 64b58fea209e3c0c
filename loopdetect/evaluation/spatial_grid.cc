#include "loopdetect/evaluation/spatial_grid.h"

#include <algorithm>
#include <cmath>

namespace loopdetect::internal {
namespace {

// Cell coordinate, clamped far inside the int64 range so that neighbour offsets cannot overflow.
// Clamping merges astronomically distant cells, which only costs distance checks.
std::int64_t CellCoordinate(double value, double cell_size) {
  constexpr double kLimit = 4.0e18;
  return static_cast<std::int64_t>(std::clamp(std::floor(value / cell_size), -kLimit, kLimit));
}

}  // namespace

SpatialGrid::Key SpatialGrid::KeyOf(const Eigen::Vector3d& p) const {
  return Key{CellCoordinate(p.x(), cell_size_), CellCoordinate(p.y(), cell_size_), CellCoordinate(p.z(), cell_size_)};
}

void SpatialGrid::Add(int id, const Eigen::Vector3d& position) { cells_[KeyOf(position)].push_back(id); }

}  // namespace loopdetect::internal
