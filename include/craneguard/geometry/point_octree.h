#pragma once
/// @file
/// An octree over a point cloud for box range queries (the paper's Table I, steps 2 and 9).

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// Points are reordered so that every node's points are one contiguous range: a node fully inside
/// the query box is copied without testing its points one by one. Immutable after construction;
/// queries are RT-safe (no allocation, bounded depth, explicit stack).
class PointOctree {
 public:
  static constexpr int kMaxDepth = 16;

  PointOctree() = default;
  /// @param leaf_size  a node with at most this many points is not split
  explicit PointOctree(const PointCloud& cloud, int leaf_size = 16);

  /// The points in octree order (a permutation of the input), frame as the input.
  const Eigen::Matrix3Xf& points() const { return points_; }
  /// original_index()[i] is the input index of points().col(i).
  const std::vector<int32_t>& original_index() const { return original_; }
  std::size_t size() const { return static_cast<std::size_t>(points_.cols()); }
  const Aabb& bounds() const { return bounds_; }

  /// Writes the octree-order indices of the points inside `box` to `out` (capacity `capacity`),
  /// returns how many were found. Stops at capacity (never more than size()).
  int QueryBox(const Aabb& box, int32_t* out, int capacity) const noexcept;

 private:
  struct Node {
    Eigen::Vector3f min, max;  // tight bounds of the node's points
    int32_t begin = 0, end = 0;
    int32_t first_child = -1;  // children are consecutive; -1 for a leaf
    int32_t num_children = 0;
  };
  void Build(int self, int begin, int end, int depth, int leaf_size);

  Eigen::Matrix3Xf points_;
  std::vector<int32_t> original_;
  std::vector<Node> nodes_;
  Aabb bounds_;
};

}  // namespace craneguard
