#include "craneguard/geometry/point_octree.h"

#include <algorithm>
#include <array>
#include <numeric>

namespace craneguard {

PointOctree::PointOctree(const PointCloud& cloud, int leaf_size) : points_(cloud.points) {
  original_.resize(static_cast<std::size_t>(points_.cols()));
  std::iota(original_.begin(), original_.end(), 0);
  bounds_ = Aabb::Of(points_);
  if (points_.cols() == 0) return;
  nodes_.reserve(static_cast<std::size_t>(2 * points_.cols() / std::max(1, leaf_size) + 16));
  nodes_.emplace_back();
  Build(0, 0, static_cast<int>(points_.cols()), 0, std::max(1, leaf_size));
}

void PointOctree::Build(int self, int begin, int end, int depth, int leaf_size) {
  const auto block = points_.middleCols(begin, end - begin);
  const Eigen::Vector3f lo = block.rowwise().minCoeff(), hi = block.rowwise().maxCoeff();
  {
    Node& node = nodes_[static_cast<std::size_t>(self)];
    node.begin = begin;
    node.end = end;
    node.min = lo;
    node.max = hi;
  }
  if (end - begin <= leaf_size || depth >= kMaxDepth || (hi - lo).maxCoeff() <= 0.0f) return;
  const Eigen::Vector3f mid = 0.5f * (lo + hi);

  // Counting sort of the node's points into the 8 octants.
  std::vector<int> octant(static_cast<std::size_t>(end - begin));
  std::array<int, 9> start{};
  for (int i = begin; i < end; ++i) {
    const Eigen::Vector3f p = points_.col(i);
    const int o = (p.x() > mid.x() ? 1 : 0) | (p.y() > mid.y() ? 2 : 0) | (p.z() > mid.z() ? 4 : 0);
    octant[static_cast<std::size_t>(i - begin)] = o;
    ++start[static_cast<std::size_t>(o + 1)];
  }
  for (int o = 0; o < 8; ++o) start[static_cast<std::size_t>(o + 1)] += start[static_cast<std::size_t>(o)];
  Eigen::Matrix3Xf sorted(3, end - begin);
  std::vector<int32_t> sorted_index(static_cast<std::size_t>(end - begin));
  std::array<int, 8> cursor;
  std::copy(start.begin(), start.begin() + 8, cursor.begin());
  for (int i = begin; i < end; ++i) {
    const int dst = cursor[static_cast<std::size_t>(octant[static_cast<std::size_t>(i - begin)])]++;
    sorted.col(dst) = points_.col(i);
    sorted_index[static_cast<std::size_t>(dst)] = original_[static_cast<std::size_t>(i)];
  }
  points_.middleCols(begin, end - begin) = sorted;
  std::copy(sorted_index.begin(), sorted_index.end(), original_.begin() + begin);

  // A node's children sit next to each other, so the node stores only the first and a count.
  std::vector<std::pair<int, int>> ranges;
  for (int o = 0; o < 8; ++o) {
    const int b = begin + start[static_cast<std::size_t>(o)], e = begin + start[static_cast<std::size_t>(o + 1)];
    if (e > b) ranges.emplace_back(b, e);
  }
  if (ranges.size() == 1) return;  // all points coincide along the split: stop here
  const int first = static_cast<int>(nodes_.size());
  nodes_[static_cast<std::size_t>(self)].first_child = first;
  nodes_[static_cast<std::size_t>(self)].num_children = static_cast<int32_t>(ranges.size());
  nodes_.resize(nodes_.size() + ranges.size());
  for (std::size_t c = 0; c < ranges.size(); ++c)
    Build(first + static_cast<int>(c), ranges[c].first, ranges[c].second, depth + 1, leaf_size);
}

int PointOctree::QueryBox(const Aabb& box, int32_t* out, int capacity) const noexcept {
  if (nodes_.empty() || box.empty()) return 0;
  // Widened by a hair so rounding to float never drops a point on the box's boundary.
  const Eigen::Vector3f qmin = (box.min.array() - 1e-6).cast<float>(), qmax = (box.max.array() + 1e-6).cast<float>();
  // Depth-first with an explicit stack: at most 7 pending siblings per level.
  std::array<int32_t, 8 * (kMaxDepth + 2)> stack;
  int top = 0;
  stack[static_cast<std::size_t>(top++)] = 0;
  int found = 0;
  while (top > 0 && found < capacity) {
    const Node& node = nodes_[static_cast<std::size_t>(stack[static_cast<std::size_t>(--top)])];
    if ((node.max.array() < qmin.array()).any() || (node.min.array() > qmax.array()).any()) continue;
    const bool inside = (node.min.array() >= qmin.array()).all() && (node.max.array() <= qmax.array()).all();
    if (inside || node.first_child < 0) {
      for (int32_t i = node.begin; i < node.end && found < capacity; ++i) {
        if (!inside) {
          const auto p = points_.col(i);
          if ((p.array() < qmin.array()).any() || (p.array() > qmax.array()).any()) continue;
        }
        out[found++] = i;
      }
      continue;
    }
    for (int c = 0; c < node.num_children; ++c) stack[static_cast<std::size_t>(top++)] = node.first_child + c;
  }
  return found;
}

}  // namespace craneguard
