#pragma once
// The dual-tree branch-and-bound closest-pair search between two k-d trees under a relative
// pose, depth first from the warm start, with a work budget. RT-safe: all memory is the caller's workspace.

#include <chrono>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "kd_tree.h"

namespace craneguard::internal {

struct DualTreeLimits {
  int64_t max_node_pairs = 100000;  ///< node pairs taken off the open list, at most
  double deadline_s = 0.0;          ///< wall-clock limit per query, s; 0 = none
};

/// One open pair: its lower bound on the squared distance, an S node and an L node.
struct OpenPair {
  float bound_sq;
  int32_t s, l;
};

/// Per-pair scratch, sized once for the smaller tree S (the one whose points are moved into the
/// other's frame L) and the open-list capacity.
struct DualTreeWorkspace {
  std::vector<OpenPair> open;            // the depth-first stack of open pairs, fixed capacity
  int32_t open_capacity = 0;
  std::vector<float> moved;              // S's points in L's frame, in S's leaf-block layout
  std::vector<float> box;                // per S node: lo[3], hi[3] of its moved points' box in L
  std::vector<uint32_t> box_stamp;       // per S node: the query number its box is from
  std::vector<float> block_box;          // per S leaf block: lo[3], hi[3] of its moved points
  std::vector<uint32_t> block_stamp;     // per S leaf block: the query number it was moved in
  uint32_t epoch = 0;
  int32_t warm_s = -1, warm_l = -1;      // last query's closest pair (reordered positions)

  void Resize(const KdTree& s, int32_t capacity);
};

enum class DualTreeOutcome { kFound, kNone, kExhausted };

struct DualTreeAnswer {
  DualTreeOutcome outcome = DualTreeOutcome::kNone;
  int32_t s = -1, l = -1;    ///< closest pair, input indices in S and L (kFound)
  double dist_sq = 0;        ///< its exact squared distance (kFound)
  double lower_bound = 0;    ///< kExhausted: no pair is closer than this, m
  int64_t node_pairs = 0;    ///< node pairs expanded
  int64_t points_s = 0, points_l = 0;  ///< points entering the leaf kernel, per leaf pair
};

/// The closest pair (s in S, l in L) with distance ≤ `threshold`, or none, or — when the budget
/// or deadline runs out or the open list is full — a lower bound on the distance.
/// Distances are exact in the brute-force backend's arithmetic: X_AB = X_WA⁻¹·X_WB applied to
/// B's point in double, compared with A's point in double; `s_is_a` says which tree is A.
/// Ties keep the lowest B index, then the lowest A index (as brute force does).
DualTreeAnswer FindClosestPairDualTree(const KdTree& s, const KdTree& l, const Eigen::Isometry3d& X_AB, bool s_is_a,
                                       double threshold, const DualTreeLimits& limits, bool warm_start,
                                       DualTreeWorkspace* ws) noexcept;

}  // namespace craneguard::internal
