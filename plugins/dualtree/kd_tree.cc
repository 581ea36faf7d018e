#include "kd_tree.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace craneguard::internal {
namespace {
// Unused slots: far from everything, yet its squared distances stay finite in float.
constexpr float kFarAway = 1e15f;
// Keys sampled per node to estimate its median: enough to keep the halves within a few percent
// of each other, few enough that choosing costs nothing next to the partition pass.
constexpr int32_t kMedianSamples = 31;

using Box = KdTree::Box;

template <int kAxis>
float Key(const KdTree::Record& r) {
  return kAxis == 0 ? r.x : kAxis == 1 ? r.y : r.z;
}

// Splits in[begin, end) into spare[begin, mid) (keys below a sampled median of axis kAxis) and
// spare[mid, end); returns mid and, in the same pass, each side's box. Branch-free: every record
// is written to both ends and only the cursor of its side advances, so the other write is
// overwritten later; the boxes take a select per coordinate. One read pass per level is what
// the build costs: at 550k points it is memory traffic, not arithmetic, that takes the time.
template <int kAxis>
int32_t Partition(const KdTree::Record* in, KdTree::Record* spare, int32_t begin, int32_t end, Box* left, Box* right) {
  const int32_t count = end - begin;
  float samples[kMedianSamples];
  const int32_t m = std::min(count, kMedianSamples), stride = count / m;
  for (int32_t k = 0; k < m; ++k) samples[k] = Key<kAxis>(in[begin + k * stride]);
  std::nth_element(samples, samples + m / 2, samples + m);
  const float split = samples[m / 2];
  Box bl = Box::Empty(), br = Box::Empty();
  int32_t l = begin, r = end - 1;
  for (int32_t k = begin; k < end; ++k) {
    const KdTree::Record rec = in[k];
    const bool go_left = Key<kAxis>(rec) < split;
    spare[l] = rec;
    spare[r] = rec;
    l += go_left ? 1 : 0;
    r -= go_left ? 0 : 1;
    const float p[3] = {rec.x, rec.y, rec.z};
    for (int i = 0; i < 3; ++i) {
      bl.lo[i] = go_left ? std::min(bl.lo[i], p[i]) : bl.lo[i];
      bl.hi[i] = go_left ? std::max(bl.hi[i], p[i]) : bl.hi[i];
      br.lo[i] = go_left ? br.lo[i] : std::min(br.lo[i], p[i]);
      br.hi[i] = go_left ? br.hi[i] : std::max(br.hi[i], p[i]);
    }
  }
  *left = bl;
  *right = br;
  return l;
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
// well under 100 ms on one core. The first version ran std::nth_element over an index array into
// the input matrix: every comparison was a cache miss and a mispredicted branch, and it took
// ~0.6 s. Now each node makes two sequential, branch-free passes over contiguous point records:
// one for its box, one that partitions it (at a sampled median of its widest axis) from one
// buffer into the other. Leaves take their slot blocks in depth-first order, so leaves that are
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
  x_.reserve(leaves * kLeafSlots);
  y_.reserve(leaves * kLeafSlots);
  z_.reserve(leaves * kLeafSlots);
  original_.reserve(leaves * kLeafSlots);
  nodes_.emplace_back();
  Build(0, 0, n, BoxOf(a.data(), 0, n), a.data(), b.data());
  float radius_sq = 0.0f;
  for (std::size_t s = 0; s < original_.size(); ++s)
    if (original_[s] >= 0) radius_sq = std::max(radius_sq, x_[s] * x_[s] + y_[s] * y_[s] + z_[s] * z_[s]);
  // Rounded up: radius() scales the float error bound, which must not come out small.
  radius_ = std::nextafter(std::sqrt(radius_sq), std::numeric_limits<float>::max());
}

// Fills nodes_[node] for the records in[begin, end); `spare` is scratch of the same size whose
// [begin, end) this node may overwrite. Children are appended as a pair, so a node needs one child
// index; the recursion depth is about log2(n / leaf_size) (sampled medians keep it balanced, and
// a split that would leave a side empty falls back to halving the range).
void KdTree::Build(int32_t node, int32_t begin, int32_t end, const Box& box, Record* in, Record* spare) {
  const float* lo = box.lo;
  const float* hi = box.hi;
  {
    KdNode& d = nodes_[static_cast<std::size_t>(node)];
    for (int i = 0; i < 3; ++i) {
      // Round the half extent up so the box still holds every point after the centre's rounding
      // (the query inflates every box by its float error bound as well).
      d.center[i] = 0.5f * (lo[i] + hi[i]);
      const float h = std::max(hi[i] - d.center[i], d.center[i] - lo[i]);
      d.half[i] = std::nextafter(h, std::numeric_limits<float>::max());
    }
    d.left = -1;
  }
  const int32_t count = end - begin;
  if (count <= leaf_size_) {
    const int32_t slot = static_cast<int32_t>(original_.size());
    for (int32_t k = 0; k < kLeafSlots; ++k) {
      const bool used = k < count;
      const Record& r = in[begin + (used ? k : 0)];
      x_.push_back(used ? r.x : kFarAway);
      y_.push_back(used ? r.y : kFarAway);
      z_.push_back(used ? r.z : kFarAway);
      original_.push_back(used ? r.index : -1);
    }
    KdNode& d = nodes_[static_cast<std::size_t>(node)];
    d.begin = slot;
    d.end = slot + count;
    return;
  }
  const int axis = (hi[0] - lo[0] >= hi[1] - lo[1]) ? (hi[0] - lo[0] >= hi[2] - lo[2] ? 0 : 2)
                                                    : (hi[1] - lo[1] >= hi[2] - lo[2] ? 1 : 2);
  Box box_left, box_right;
  const int32_t mid0 = axis == 0   ? Partition<0>(in, spare, begin, end, &box_left, &box_right)
                       : axis == 1 ? Partition<1>(in, spare, begin, end, &box_left, &box_right)
                                   : Partition<2>(in, spare, begin, end, &box_left, &box_right);
  int32_t mid = mid0;
  if (mid == begin || mid == end) {
    // Every key on one side of the sample median (many equal keys): halve by position. The
    // boxes may overlap then, which costs speed, never correctness.
    std::copy(in + begin, in + end, spare + begin);
    mid = begin + count / 2;
    box_left = BoxOf(spare, begin, mid);
    box_right = BoxOf(spare, mid, end);
  }
  const int32_t left = static_cast<int32_t>(nodes_.size());
  nodes_[static_cast<std::size_t>(node)].left = left;
  nodes_.emplace_back();
  nodes_.emplace_back();
  Build(left, begin, mid, box_left, spare, in);
  Build(left + 1, mid, end, box_right, spare, in);
}

}  // namespace craneguard::internal
