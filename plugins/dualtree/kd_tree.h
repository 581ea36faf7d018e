#pragma once
// A k-d tree over one object's points, built once per object (or per new scan) off the
// real-time thread: median splits on the widest axis, leaves of at most `leaf_size` points, each
// node with the tight box of its points. The points are stored reordered by leaf, each leaf one
// block of its x, y and z coordinates, so the SIMD kernel streams a leaf from one place (three
// separate arrays cost three cache misses a leaf on a 550k-point scan).

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace craneguard::internal {

constexpr int kLeafSlots = 8;  // the most points a leaf holds; one AVX register of floats

struct KdNode {
  float lo[3], hi[3];  // the tight box of the node's points, object frame, m
  int32_t begin;    // the first slot of the node's first leaf block (leaf blocks are in depth-first order)
  int32_t end;      // leaves: one past its last point (≤ begin + kLeafSlots); inner nodes: one past its last block
  int32_t left;     // children are nodes left and left + 1; −1 for a leaf
  bool leaf() const { return left < 0; }
  /// Half its longest side, m.
  float size() const { return 0.5f * std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}); }
};

class KdTree {
 public:
  /// One point during the build.
  struct Record {
    float x, y, z;
    int32_t index;  // column in the input
  };
  /// The box of some records during the build.
  struct Box {
    float lo[3], hi[3];
    static Box Empty() {
      constexpr float inf = std::numeric_limits<float>::infinity();
      return {{inf, inf, inf}, {-inf, -inf, -inf}};
    }
  };

  KdTree() = default;
  /// @pre points are finite, 1 ≤ leaf_size ≤ kLeafSlots.
  KdTree(const Eigen::Matrix3Xf& points, int leaf_size);

  const std::vector<KdNode>& nodes() const { return nodes_; }
  /// The leaf block that starts at slot `begin` (a multiple of kLeafSlots): its x, then its y,
  /// then its z coordinates, kLeafSlots each. Unused slots repeat the leaf's first point, so a
  /// minimum or a box over all kLeafSlots lanes is the leaf's own.
  const float* block(int32_t begin) const { return &blocks_[static_cast<std::size_t>(begin) * 3]; }
  /// Every leaf block, num_slots() * 3 floats.
  const float* blocks() const { return blocks_.data(); }
  /// One slot's coordinate (axis 0–2).
  float coord(int32_t slot, int axis) const {
    return blocks_[static_cast<std::size_t>(slot / kLeafSlots) * 3 * kLeafSlots + static_cast<std::size_t>(axis * kLeafSlots + slot % kLeafSlots)];
  }
  /// Input index of the point in slot k; −1 for an unused slot.
  int32_t original(int32_t k) const { return original_[static_cast<std::size_t>(k)]; }
  /// The input points, in input order (the double re-evaluation reads these, as brute does).
  const Eigen::Matrix3Xf& points() const { return points_; }
  int32_t size() const { return static_cast<int32_t>(points_.cols()); }
  int32_t num_slots() const { return static_cast<int32_t>(original_.size()); }
  int leaf_size() const { return leaf_size_; }
  /// max |p| over the points: scales the float rounding bound.
  float radius() const { return radius_; }

 private:
  Box Build(int32_t node, int32_t begin, int32_t end, Record* in, Record* spare);

  std::vector<KdNode> nodes_;
  std::vector<float> blocks_;  // per leaf: x[8], y[8], z[8] (one cache-line pair, not three lines)
  std::vector<int32_t> original_;
  Eigen::Matrix3Xf points_;
  int leaf_size_ = 8;
  float radius_ = 0.0f;
};

}  // namespace craneguard::internal
