#include "kd_tree.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace craneguard::internal {
namespace {
// Unused slots: far from everything, yet its squared distances stay finite in float.
constexpr float kFarAway = 1e15f;
}  // namespace

KdTree::KdTree(const Eigen::Matrix3Xf& points, int leaf_size)
    : points_(points), leaf_size_(std::clamp(leaf_size, 1, kLeafSlots)) {
  const int32_t n = static_cast<int32_t>(points.cols());
  std::vector<int32_t> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  nodes_.reserve(static_cast<std::size_t>(4 * (n / leaf_size_) + 4));
  if (n > 0) {
    nodes_.emplace_back();
    Build(0, 0, n, &order);
  }
  // Leaves got their slot blocks in build order; fill them.
  int32_t leaves = 0;
  for (const KdNode& d : nodes_) leaves += d.leaf() ? 1 : 0;
  const std::size_t slots = static_cast<std::size_t>(leaves) * kLeafSlots;
  x_.assign(slots, kFarAway);
  y_.assign(slots, kFarAway);
  z_.assign(slots, kFarAway);
  original_.assign(slots, -1);
  int32_t next = 0;
  for (KdNode& d : nodes_) {
    if (!d.leaf()) continue;
    const int32_t first = d.begin, count = d.end - d.begin, slot = next * kLeafSlots;
    for (int32_t k = 0; k < count; ++k) {
      const int32_t i = order[static_cast<std::size_t>(first + k)];
      const auto c = points.col(i);
      const auto s = static_cast<std::size_t>(slot + k);
      x_[s] = c.x();
      y_[s] = c.y();
      z_[s] = c.z();
      original_[s] = i;
      radius_ = std::max(radius_, c.norm());
    }
    d.begin = slot;
    d.end = slot + count;
    ++next;
  }
}

// Fills nodes_[node] for the points order[begin, end) (positions in `order` for now; the
// constructor turns a leaf's range into its slot block). Children are appended as a pair, so a
// node needs one child index; the recursion depth is log2(n / leaf_size).
void KdTree::Build(int32_t node, int32_t begin, int32_t end, std::vector<int32_t>* order) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (int32_t k = begin; k < end; ++k) {
    const auto c = points_.col((*order)[static_cast<std::size_t>(k)]);
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  KdNode& d = nodes_[static_cast<std::size_t>(node)];
  for (int i = 0; i < 3; ++i) {
    // Round the half extent up so the box still holds every point after the centre's rounding
    // (the query inflates every box by its float error bound as well).
    d.center[i] = 0.5f * (lo[i] + hi[i]);
    const float h = std::max(hi[i] - d.center[i], d.center[i] - lo[i]);
    d.half[i] = std::nextafter(h, std::numeric_limits<float>::max());
  }
  d.begin = begin;
  d.end = end;
  d.left = -1;
  if (end - begin <= leaf_size_) return;
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int32_t mid = begin + (end - begin) / 2;
  std::nth_element(order->begin() + begin, order->begin() + mid, order->begin() + end,
                   [&](int32_t a, int32_t b) { return points_(axis, a) < points_(axis, b); });
  const int32_t left = static_cast<int32_t>(nodes_.size());
  d.left = left;  // before the emplace below, which may move `d`
  nodes_.emplace_back();
  nodes_.emplace_back();
  Build(left, begin, mid, order);
  Build(left + 1, mid, end, order);
}

}  // namespace craneguard::internal
