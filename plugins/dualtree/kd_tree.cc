#include "kd_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace craneguard::internal {
namespace {
// Keys sampled per node to estimate its median: enough to keep the halves within a few percent
// of each other, few enough that choosing costs nothing next to the partition pass.
constexpr int32_t kMedianSamples = 31;

using Box = KdTree::Box;

template <int kAxis>
float Key(const KdTree::Record& r) {
  return kAxis == 0 ? r.x : kAxis == 1 ? r.y : r.z;
}

// Partitions in[begin, end) into spare[begin, mid) (keys below `split` on axis kAxis) and
// spare[mid, end); returns mid. Branch-free: every record is written to both ends and only the
// cursor of its side advances, so the other write is overwritten later.
template <int kAxis>
int32_t Partition(const KdTree::Record* in, KdTree::Record* spare, int32_t begin, int32_t end, float split) {
  int32_t l = begin, r = end - 1;
  for (int32_t k = begin; k < end; ++k) {
    const KdTree::Record rec = in[k];
    const int32_t go_left = Key<kAxis>(rec) < split;
    spare[l] = rec;
    spare[r] = rec;
    l += go_left;
    r -= 1 - go_left;
  }
  return l;
}

Box Union(const Box& a, const Box& b) {
  Box u;
  for (int i = 0; i < 3; ++i) {
    u.lo[i] = std::min(a.lo[i], b.lo[i]);
    u.hi[i] = std::max(a.hi[i], b.hi[i]);
  }
  return u;
}

Box BoxOf(const KdTree::Record* in, int32_t begin, int32_t end) {
  Box b = Box::Empty();
  for (int32_t k = begin; k < end; ++k) {
    const float p[3] = {in[k].x, in[k].y, in[k].z};
    for (int i = 0; i < 3; ++i) {
      b.lo[i] = std::min(b.lo[i], p[i]);
      b.hi[i] = std::max(b.hi[i], p[i]);
    }
  }
  return b;
}

}  // namespace

// Why the build looks like this: it has to turn a new 550k-point scan into a query-ready tree in
// about 100 ms on one core. The first version ran std::nth_element over an index array into the
// input matrix: every comparison was a cache miss and a mispredicted branch, and it took ~0.6 s.
// Now each node makes one sequential, branch-free pass over contiguous point records that
// partitions them (at a sampled median of a sample's widest axis) from one buffer into the other,
// and boxes are built bottom-up. Leaves take their slot blocks in depth-first order, so leaves that are
// near in space are near in memory too.
KdTree::KdTree(const Eigen::Matrix3Xf& points, int leaf_size)
    : points_(points), leaf_size_(std::clamp(leaf_size, 1, kLeafSlots)) {
  const int32_t n = static_cast<int32_t>(points.cols());
  if (n == 0) return;
  std::vector<Record> a(static_cast<std::size_t>(n)), b(static_cast<std::size_t>(n));
  for (int32_t i = 0; i < n; ++i) a[static_cast<std::size_t>(i)] = {points(0, i), points(1, i), points(2, i), i};
  // Near-median splits leave between leaf_size/2 and leaf_size points a leaf, so these usually
  // suffice; the vectors grow if a skewed cloud needs more.
  const std::size_t leaves = static_cast<std::size_t>(2 * (n / leaf_size_) + 2);
  nodes_.reserve(2 * leaves);
  blocks_.reserve(leaves * 3 * kLeafSlots);
  original_.reserve(leaves * kLeafSlots);
  nodes_.emplace_back();
  Build(0, 0, n, a.data(), b.data());
  float radius_sq = 0.0f;
  for (int32_t s = 0; s < num_slots(); ++s) {
    if (original_[static_cast<std::size_t>(s)] < 0) continue;
    const float x = coord(s, 0), y = coord(s, 1), z = coord(s, 2);
    radius_sq = std::max(radius_sq, x * x + y * y + z * z);
  }
  // Rounded up: radius() scales the float error bound, which must not come out small.
  radius_ = std::nextafter(std::sqrt(radius_sq), std::numeric_limits<float>::max());
}

// Fills nodes_[node] for the records in[begin, end) and returns their box; `spare` is scratch of
// the same size whose [begin, end) this node may overwrite. Children are appended as a pair, so a
// node needs one child index; the recursion depth is about log2(n / leaf_size) (sampled medians
// keep it balanced). A split that would leave a side empty puts the points on the median's plane
// to one side, or else splits the node's exact widest extent at its middle: children never
// overlap, whatever the layout (only identical points are halved by position).
// The split axis is the widest of a sample's box, and the node's own box is the union of its
// children's: one pass over a node's records (the partition) instead of two.
KdTree::Box KdTree::Build(int32_t node, int32_t begin, int32_t end, Record* in, Record* spare) {
  const int32_t count = end - begin;
  Box box;
  if (count <= leaf_size_) {
    box = BoxOf(in, begin, end);
    const int32_t slot = static_cast<int32_t>(original_.size());
    for (int axis = 0; axis < 3; ++axis)
      for (int32_t k = 0; k < kLeafSlots; ++k) {
        const Record& r = in[begin + (k < count ? k : 0)];
        blocks_.push_back(axis == 0 ? r.x : axis == 1 ? r.y : r.z);
      }
    for (int32_t k = 0; k < kLeafSlots; ++k) original_.push_back(k < count ? in[begin + k].index : -1);
    KdNode& d = nodes_[static_cast<std::size_t>(node)];
    d.begin = slot;
    d.end = slot + count;
    d.left = -1;
  } else {
    Record samples[kMedianSamples];
    const int32_t m = std::min(count, kMedianSamples), stride = count / m;
    for (int32_t k = 0; k < m; ++k) samples[k] = in[begin + k * stride];
    const Box sampled = BoxOf(samples, 0, m);
    const float ex = sampled.hi[0] - sampled.lo[0], ey = sampled.hi[1] - sampled.lo[1], ez = sampled.hi[2] - sampled.lo[2];
    const int axis = ex >= ey ? (ex >= ez ? 0 : 2) : (ey >= ez ? 1 : 2);
    float keys[kMedianSamples];
    for (int32_t k = 0; k < m; ++k) keys[k] = axis == 0 ? samples[k].x : axis == 1 ? samples[k].y : samples[k].z;
    std::nth_element(keys, keys + m / 2, keys + m);
    const float split = keys[m / 2];
    const auto partition = [&](int a, float at) {
      return a == 0 ? Partition<0>(in, spare, begin, end, at) : a == 1 ? Partition<1>(in, spare, begin, end, at)
                                                                      : Partition<2>(in, spare, begin, end, at);
    };
    int32_t mid = partition(axis, split);
    if (mid == begin) {
      // Nothing below the sample median: it is the smallest key, shared by many points (a floor
      // plane where a wall makes this axis the widest). Those points go left, the rest right.
      mid = partition(axis, std::nextafter(split, std::numeric_limits<float>::infinity()));
    }
    if (mid == begin || mid == end) {
      // Every point has that one key (or the sample missed the spread): split the node's own
      // widest axis at its middle, which leaves its lowest point left and its highest right.
      const Box exact = BoxOf(in, begin, end);
      int wide = 0;
      for (int a = 1; a < 3; ++a)
        if (exact.hi[a] - exact.lo[a] > exact.hi[wide] - exact.lo[wide]) wide = a;
      const float middle = 0.5f * (exact.lo[wide] + exact.hi[wide]);
      if (exact.hi[wide] > exact.lo[wide]) {
        // Above the lowest key even where the middle rounds down onto it.
        mid = partition(wide, std::max(middle, std::nextafter(exact.lo[wide], std::numeric_limits<float>::infinity())));
      }
      if (mid == begin || mid == end) {
        // Identical points only: halve by position (their boxes are the same point).
        std::copy(in + begin, in + end, spare + begin);
        mid = begin + count / 2;
      }
    }
    const int32_t left = static_cast<int32_t>(nodes_.size());
    nodes_[static_cast<std::size_t>(node)].left = left;
    nodes_.emplace_back();
    nodes_.emplace_back();
    const Box box_left = Build(left, begin, mid, spare, in);
    const Box box_right = Build(left + 1, mid, end, spare, in);
    box = Union(box_left, box_right);
    KdNode& d = nodes_[static_cast<std::size_t>(node)];
    d.begin = nodes_[static_cast<std::size_t>(left)].begin;
    d.end = static_cast<int32_t>(original_.size());
  }
  KdNode& d = nodes_[static_cast<std::size_t>(node)];
  for (int i = 0; i < 3; ++i) {
    d.lo[i] = box.lo[i];
    d.hi[i] = box.hi[i];
  }
  return box;
}

}  // namespace craneguard::internal
