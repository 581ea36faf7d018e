// Best-first dual-tree branch and bound. Why each piece:
// - S (the tree with fewer nodes, a 1000-point link) is moved into L's frame, lazily per node
//   and per leaf, so a query never touches more of either cloud than its search reaches.
// - A node pair's bound is the distance between L's box and the axis-aligned box (in L) of S's
//   moved box: a true lower bound, since that box holds the moved one.
// - The leaf kernel runs in float on fixed 8-slot blocks; every box is inflated by a bound on the
//   float rounding (eps), and a leaf pair whose float minimum is within eps of the best so far is
//   re-evaluated in double in brute force's own arithmetic: the answer is brute force's pair.
// - Best first: the open pair with the smallest bound next, so the search stops as soon as that
//   bound exceeds the best distance found (or the margin), and a search cut short by its budget
//   still knows that nothing is closer than the top of its heap.

#include "dual_tree_query.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>

namespace craneguard::internal {

void DualTreeWorkspace::Resize(const KdTree& s, int32_t capacity) {
  open.assign(static_cast<std::size_t>(capacity), OpenPair{0.0f, 0, 0});
  open_capacity = capacity;
  sx.assign(static_cast<std::size_t>(s.num_slots()), 0.0f);
  sy.assign(static_cast<std::size_t>(s.num_slots()), 0.0f);
  sz.assign(static_cast<std::size_t>(s.num_slots()), 0.0f);
  box.assign(6 * s.nodes().size(), 0.0f);
  box_stamp.assign(s.nodes().size(), 0);
  point_stamp.assign(s.nodes().size(), 0);
  epoch = 0;
  warm_s = warm_l = -1;
}

namespace {

// |a − X_AB·b|² exactly as TransformPoints + FindClosestPair compute it (same operations in the
// same order, no contraction), so equal pairs give bit-equal distances.
inline double ExactDistSq(const Eigen::Isometry3d& X_AB, const Eigen::Matrix3Xf& A, int32_t ia, const Eigen::Matrix3Xf& B,
                          int32_t ib) noexcept {
  const Eigen::Matrix3d& R = X_AB.linear();
  const Eigen::Vector3d& t = X_AB.translation();
  const double px = B(0, ib), py = B(1, ib), pz = B(2, ib);
  const double bx = R(0, 0) * px + R(0, 1) * py + R(0, 2) * pz + t.x();
  const double by = R(1, 0) * px + R(1, 1) * py + R(1, 2) * pz + t.y();
  const double bz = R(2, 0) * px + R(2, 1) * py + R(2, 2) * pz + t.z();
  const double ax = A(0, ia), ay = A(1, ia), az = A(2, ia);
  const double dx = ax - bx, dy = ay - by, dz = az - bz;
  return dx * dx + dy * dy + dz * dz;
}

// The smallest squared distance between S's moved leaf points (ns ≤ 8) and one 8-slot L block.
#if defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx2", "default")))
#endif
__attribute__((optimize("finite-math-only", "no-signed-zeros")))
float LeafMinSq(const float* __restrict lx, const float* __restrict ly, const float* __restrict lz, const float* sx,
                const float* sy, const float* sz, int32_t ns) noexcept {
  float m[kLeafSlots];
  for (int i = 0; i < kLeafSlots; ++i) m[i] = FLT_MAX;
  for (int32_t j = 0; j < ns; ++j) {
    const float px = sx[j], py = sy[j], pz = sz[j];
    for (int i = 0; i < kLeafSlots; ++i) {
      const float dx = lx[i] - px, dy = ly[i] - py, dz = lz[i] - pz;
      const float d = dx * dx + dy * dy + dz * dz;
      m[i] = d < m[i] ? d : m[i];
    }
  }
  float r = m[0];
  for (int i = 1; i < kLeafSlots; ++i) r = m[i] < r ? m[i] : r;
  return r;
}

// A function object, not a function: std::push_heap/pop_heap inline it then (through a function
// pointer they did not, and the heap was a third of a query's time).
struct HeapLess {
  bool operator()(const OpenPair& a, const OpenPair& b) const { return a.bound_sq > b.bound_sq; }  // min-heap
};

// The float filter for a squared limit: every pair whose exact distance is ≤ √limit has a float
// squared distance ≤ this.
inline float Filter(double limit_sq, float eps) noexcept {
  if (!std::isfinite(limit_sq)) return FLT_MAX;
  const double r = std::sqrt(limit_sq) + eps;
  return std::nextafter(static_cast<float>(r * r), FLT_MAX);
}

}  // namespace

DualTreeAnswer FindClosestPairDualTree(const KdTree& S, const KdTree& L, const Eigen::Isometry3d& X_AB, bool s_is_a,
                                       double threshold, const DualTreeLimits& limits, bool warm_start,
                                       DualTreeWorkspace* ws) noexcept {
  DualTreeAnswer ans;
  if (S.size() == 0 || L.size() == 0 || ws->open_capacity < 1) return ans;
  if (++ws->epoch == 0) {
    std::fill(ws->box_stamp.begin(), ws->box_stamp.end(), 0u);
    std::fill(ws->point_stamp.begin(), ws->point_stamp.end(), 0u);
    ws->epoch = 1;
  }
  const uint32_t epoch = ws->epoch;
  const Eigen::Isometry3d X_LS = s_is_a ? Eigen::Isometry3d(X_AB.inverse()) : X_AB;
  const Eigen::Matrix3f R = X_LS.linear().cast<float>();
  const Eigen::Matrix3f R_abs = R.cwiseAbs();
  const Eigen::Vector3f t = X_LS.translation().cast<float>();
  // A bound on every float rounding below (moved coordinates, box centres, differences): a few
  // ulps of the largest coordinate involved, with a wide safety factor.
  const float eps = 1e-6f + 32.0f * FLT_EPSILON * (t.norm() + S.radius() + L.radius());

  const auto& s_nodes = S.nodes();
  const auto& l_nodes = L.nodes();
  auto exact = [&](int32_t slot_s, int32_t slot_l) {
    const int32_t is = S.original(slot_s), il = L.original(slot_l);
    return s_is_a ? ExactDistSq(X_AB, S.points(), is, L.points(), il) : ExactDistSq(X_AB, L.points(), il, S.points(), is);
  };
  const double limit0 = threshold * threshold;
  double best = std::numeric_limits<double>::infinity();
  int32_t best_s = -1, best_l = -1;
  // Brute force's order among equal distances: lowest B index, then lowest A index.
  auto better = [&](double d, int32_t slot_s, int32_t slot_l) {
    if (d > limit0) return false;
    if (best_s < 0 || d < best) return true;
    if (d > best) return false;
    const int32_t s_new = S.original(slot_s), l_new = L.original(slot_l);
    const int32_t s_old = S.original(best_s), l_old = L.original(best_l);
    const int32_t b_new = s_is_a ? l_new : s_new, b_old = s_is_a ? l_old : s_old;
    const int32_t a_new = s_is_a ? s_new : l_new, a_old = s_is_a ? s_old : l_old;
    return b_new < b_old || (b_new == b_old && a_new < a_old);
  };
  if (warm_start && ws->warm_s >= 0 && ws->warm_l >= 0) {
    const double d = exact(ws->warm_s, ws->warm_l);
    if (better(d, ws->warm_s, ws->warm_l)) {
      best = d;
      best_s = ws->warm_s;
      best_l = ws->warm_l;
    }
  }
  double limit = std::min(best, limit0);
  float filter = Filter(limit, eps);

  const float r[3][3] = {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}};
  const float ra[3][3] = {{R_abs(0, 0), R_abs(0, 1), R_abs(0, 2)},
                          {R_abs(1, 0), R_abs(1, 1), R_abs(1, 2)},
                          {R_abs(2, 0), R_abs(2, 1), R_abs(2, 2)}};
  const float tv[3] = {t.x(), t.y(), t.z()};
  auto box_of = [&](int32_t sn) -> const float* {
    float* b = &ws->box[6 * static_cast<std::size_t>(sn)];
    if (ws->box_stamp[static_cast<std::size_t>(sn)] != epoch) {
      const KdNode& n = s_nodes[static_cast<std::size_t>(sn)];
      for (int i = 0; i < 3; ++i) {
        b[i] = r[i][0] * n.center[0] + r[i][1] * n.center[1] + r[i][2] * n.center[2] + tv[i];
        b[3 + i] = ra[i][0] * n.half[0] + ra[i][1] * n.half[1] + ra[i][2] * n.half[2] + eps;
      }
      ws->box_stamp[static_cast<std::size_t>(sn)] = epoch;
    }
    return b;
  };
  auto bound = [&](int32_t sn, int32_t ln) {
    const float* b = box_of(sn);
    const KdNode& n = l_nodes[static_cast<std::size_t>(ln)];
    float g[3];
    for (int i = 0; i < 3; ++i) {
      const float gap = std::fabs(b[i] - n.center[i]) - b[3 + i] - n.half[i];
      g[i] = gap > 0.0f ? gap : 0.0f;
    }
    return g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
  };
  // A moved S point (its slot) against an L node's box; the point's own rounding is within eps.
  auto point_bound = [&](int32_t slot, int32_t ln) {
    const KdNode& n = l_nodes[static_cast<std::size_t>(ln)];
    const std::size_t k = static_cast<std::size_t>(slot);
    const float p[3] = {ws->sx[k], ws->sy[k], ws->sz[k]};
    float g[3];
    for (int i = 0; i < 3; ++i) {
      const float gap = std::fabs(p[i] - n.center[i]) - eps - n.half[i];
      g[i] = gap > 0.0f ? gap : 0.0f;
    }
    return g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
  };
  // Depth-first search of L's subtree under `root` for S's moved point in `slot`; false when the
  // budget ran out (or the fixed stack would overflow, which a sane tree never makes it).
  auto point_search = [&](int32_t slot, int32_t root) {
    constexpr int kStack = 128;
    struct Entry {
      float bound_sq;
      int32_t node;
    } stack[kStack];
    int sp = 0;
    stack[sp++] = {point_bound(slot, root), root};
    const std::size_t k = static_cast<std::size_t>(slot);
    const float px = ws->sx[k], py = ws->sy[k], pz = ws->sz[k];
    while (sp > 0) {
      const Entry e = stack[--sp];
      if (e.bound_sq > limit) continue;
      if (ans.node_pairs >= limits.max_node_pairs) return false;
      ++ans.node_pairs;
      const KdNode& n = l_nodes[static_cast<std::size_t>(e.node)];
      if (n.leaf()) {
        const float* lx = L.block(n.begin);
        const float* ly = lx + kLeafSlots;
        const float* lz = ly + kLeafSlots;
        ans.points_s += 1;
        ans.points_l += n.end - n.begin;
        for (int32_t i = 0; i < n.end - n.begin; ++i) {
          const float dx = lx[i] - px, dy = ly[i] - py, dz = lz[i] - pz;
          if (dx * dx + dy * dy + dz * dz > filter) continue;
          const double d = exact(slot, n.begin + i);
          if (!better(d, slot, n.begin + i)) continue;
          best = d;
          best_s = slot;
          best_l = n.begin + i;
          limit = std::min(best, limit0);
          filter = Filter(limit, eps);
        }
        continue;
      }
      if (sp + 2 > kStack) return false;
      const float b0 = point_bound(slot, n.left), b1 = point_bound(slot, n.left + 1);
      // The nearer child on top of the stack.
      if (b0 <= b1) {
        stack[sp++] = {b1, n.left + 1};
        stack[sp++] = {b0, n.left};
      } else {
        stack[sp++] = {b0, n.left};
        stack[sp++] = {b1, n.left + 1};
      }
    }
    return true;
  };
  auto moved_points = [&](int32_t sn, const KdNode& n) {
    if (ws->point_stamp[static_cast<std::size_t>(sn)] == epoch) return;
    for (int32_t k = n.begin; k < n.end; ++k) {
      const float p[3] = {S.coord(k, 0), S.coord(k, 1), S.coord(k, 2)};
      const auto i = static_cast<std::size_t>(k);
      ws->sx[i] = r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + tv[0];
      ws->sy[i] = r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + tv[1];
      ws->sz[i] = r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + tv[2];
    }
    ws->point_stamp[static_cast<std::size_t>(sn)] = epoch;
  };

  OpenPair* heap = ws->open.data();
  int32_t open = 0;
  const int32_t capacity = ws->open_capacity;
  const bool timed = limits.deadline_s > 0.0;
  const auto deadline = timed ? std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                                       std::chrono::duration<double>(limits.deadline_s))
                              : std::chrono::steady_clock::time_point::max();
  const float root = bound(0, 0);
  if (root <= limit) heap[open++] = {root, 0, 0};
  bool exhausted = false;
  float frontier = 0.0f;  // the smallest open bound when the search stopped short
  while (open > 0) {
    const OpenPair top = heap[0];
    if (top.bound_sq > limit) break;
    if (ans.node_pairs >= limits.max_node_pairs ||
        (timed && (ans.node_pairs & 63) == 63 && std::chrono::steady_clock::now() > deadline)) {
      exhausted = true;
      frontier = top.bound_sq;
      break;
    }
    std::pop_heap(heap, heap + open, HeapLess{});
    --open;
    ++ans.node_pairs;
    const KdNode& nl = l_nodes[static_cast<std::size_t>(top.l)];
    const KdNode& ns = s_nodes[static_cast<std::size_t>(top.s)];
    if (ns.leaf() && !nl.leaf() && nl.size() <= ns.size()) {
      // L is finer than this S leaf: its box bound is now the loose one, so go on per S point,
      // depth first and nearer child first, whose bound against an L box is tight (a dense scan
      // would otherwise pair every S leaf with every L leaf within a leaf's width of it). The
      // popped pair's bound covers everything below it, so a budget spent here still leaves a
      // true lower bound.
      moved_points(top.s, ns);
      for (int32_t k = ns.begin; k < ns.end && !exhausted; ++k)
        if (!point_search(k, top.l)) {
          exhausted = true;
          frontier = top.bound_sq;
        }
      if (exhausted) break;
      continue;
    }
    if (ns.leaf() && nl.leaf()) {
      moved_points(top.s, ns);
      const int32_t count = ns.end - ns.begin;
      const float* mx = &ws->sx[static_cast<std::size_t>(ns.begin)];
      const float* my = &ws->sy[static_cast<std::size_t>(ns.begin)];
      const float* mz = &ws->sz[static_cast<std::size_t>(ns.begin)];
      const float* lx = L.block(nl.begin);
      const float* ly = lx + kLeafSlots;
      const float* lz = ly + kLeafSlots;
      ans.points_s += count;
      ans.points_l += nl.end - nl.begin;
      if (LeafMinSq(lx, ly, lz, mx, my, mz, count) > filter) continue;
      for (int32_t j = 0; j < count; ++j) {
        for (int32_t i = 0; i < nl.end - nl.begin; ++i) {
          const float dx = lx[i] - mx[j], dy = ly[i] - my[j], dz = lz[i] - mz[j];
          if (dx * dx + dy * dy + dz * dz > filter) continue;
          const double d = exact(ns.begin + j, nl.begin + i);
          if (!better(d, ns.begin + j, nl.begin + i)) continue;
          best = d;
          best_s = ns.begin + j;
          best_l = nl.begin + i;
          limit = std::min(best, limit0);
          filter = Filter(limit, eps);
        }
      }
      continue;
    }
    // Split the bigger node (a leaf never): the bounds tighten fastest that way.
    const bool split_s = nl.leaf() || (!ns.leaf() && ns.size() >= nl.size());
    for (int c = 0; c < 2; ++c) {
      const int32_t cs = split_s ? ns.left + c : top.s;
      const int32_t cl = split_s ? top.l : nl.left + c;
      const float lb = bound(cs, cl);
      if (lb > limit) continue;
      if (open == capacity) {
        // The open list is full: stop here; the popped pair's bound covers its children.
        exhausted = true;
        frontier = top.bound_sq;
        break;
      }
      heap[open++] = {lb, cs, cl};
      std::push_heap(heap, heap + open, HeapLess{});
    }
    if (exhausted) break;
  }
  if (best_s >= 0) {
    ws->warm_s = best_s;
    ws->warm_l = best_l;
  }
  if (exhausted) {
    ans.outcome = DualTreeOutcome::kExhausted;
    ans.lower_bound = std::sqrt(std::min(static_cast<double>(frontier), best));
    return ans;
  }
  if (best_s < 0) return ans;
  ans.outcome = DualTreeOutcome::kFound;
  ans.s = S.original(best_s);
  ans.l = L.original(best_l);
  ans.dist_sq = best;
  return ans;
}

}  // namespace craneguard::internal
