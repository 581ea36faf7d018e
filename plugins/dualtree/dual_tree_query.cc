// Dual-tree branch and bound, depth first. Why each piece:
// - S (the tree with fewer nodes, a 1000-point link) is moved into L's frame, lazily, one leaf
//   block at a time, so a far query moves no point and a close one only the blocks it reaches.
// - A node pair's bound is the distance between L's box and S's box in L: for small S subtrees
//   the tight box of their moved points, for large ones the axis-aligned hull of their moved box
//   (loose by up to √3, but a true bound). Tight boxes halved the pairs a close query opens.
// - The leaf kernel runs in float on fixed 8-slot blocks; every bound is lowered by a bound on the
//   float rounding (eps), and a leaf pair whose float minimum is within eps of the best so far is
//   re-evaluated in double in brute force's own arithmetic: the answer is brute force's pair.
// - Depth first with the nearer child first, from the warm start's distance: the best pair is
//   usually known before the first step, so the order barely matters, and a stack costs a
//   fraction of a heap (the heap was a third of a query). A search cut short by its budget still
//   knows that nothing is closer than the smallest bound left open on its stack.

#include "dual_tree_query.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>

namespace craneguard::internal {
void DualTreeWorkspace::Resize(const KdTree& s, int32_t capacity) {
  open.assign(static_cast<std::size_t>(capacity), OpenPair{0.0f, 0, 0});
  open_capacity = capacity;
  moved.assign(3 * static_cast<std::size_t>(s.num_slots()), 0.0f);
  box.assign(6 * s.nodes().size(), 0.0f);
  box_stamp.assign(s.nodes().size(), 0);
  block_box.assign(6 * static_cast<std::size_t>(s.num_slots() / kLeafSlots), 0.0f);
  block_stamp.assign(static_cast<std::size_t>(s.num_slots() / kLeafSlots), 0);
  epoch = 0;
  warm_s = warm_l = -1;
}

namespace {
// Inner S nodes of at most this many leaf blocks get the tight box of their moved points (each
// block is moved once per query, and its box is kept); larger ones the hull of their moved box.
// Tight boxes decide how many pairs a close query opens; the limit keeps a far query from moving
// the whole cloud (16: measured best of 4, 16, 64 and all on the bench's workload).
constexpr int32_t kTightBlocks = 16;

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

// One S leaf block into L's frame (x[8], y[8], z[8] in, the same layout out), and the box of its
// moved points: unused slots repeat the leaf's first point, so the box over all lanes is the
// leaf's own.
inline void MoveBlock(const float* __restrict in, const float (&r)[3][3], const float (&t)[3], float* __restrict out,
                      float* __restrict box) noexcept {
  typedef float V __attribute__((vector_size(kLeafSlots * sizeof(float))));
  V x, y, z;
  __builtin_memcpy(&x, in, sizeof(V));
  __builtin_memcpy(&y, in + kLeafSlots, sizeof(V));
  __builtin_memcpy(&z, in + 2 * kLeafSlots, sizeof(V));
  const V o[3] = {r[0][0] * x + r[0][1] * y + r[0][2] * z + t[0], r[1][0] * x + r[1][1] * y + r[1][2] * z + t[1],
                  r[2][0] * x + r[2][1] * y + r[2][2] * z + t[2]};
  __builtin_memcpy(out, &o[0], sizeof(V));
  __builtin_memcpy(out + kLeafSlots, &o[1], sizeof(V));
  __builtin_memcpy(out + 2 * kLeafSlots, &o[2], sizeof(V));
  for (int a = 0; a < 3; ++a) {
    float lo = o[a][0], hi = lo;
    for (int i = 1; i < kLeafSlots; ++i) {
      lo = o[a][i] < lo ? o[a][i] : lo;
      hi = o[a][i] > hi ? o[a][i] : hi;
    }
    box[a] = lo;
    box[3 + a] = hi;
  }
}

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
    std::fill(ws->block_stamp.begin(), ws->block_stamp.end(), 0u);
    ws->epoch = 1;
  }
  const uint32_t epoch = ws->epoch;
  const Eigen::Isometry3d X_LS = s_is_a ? Eigen::Isometry3d(X_AB.inverse()) : X_AB;
  const Eigen::Matrix3f R = X_LS.linear().cast<float>();
  const Eigen::Vector3f t = X_LS.translation().cast<float>();
  // A bound on every float rounding below (moved coordinates, box sides, differences): a few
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
  const float tv[3] = {t.x(), t.y(), t.z()};
  // L node against an L-frame box lo[3], hi[3] (S's moved box, or a point when lo = hi).
  auto gap_sq = [&](const float* lo, const float* hi, int32_t ln) {
    const KdNode& n = l_nodes[static_cast<std::size_t>(ln)];
    float g[3];
    for (int i = 0; i < 3; ++i) {
      const float gap = std::max(lo[i] - n.hi[i], n.lo[i] - hi[i]) - eps;
      g[i] = gap > 0.0f ? gap : 0.0f;
    }
    return g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
  };

  // S's node boxes in L, each computed the first time a pair needs it: a leaf's, and an inner
  // node's of at most kTightBlocks blocks, is the tight box of its moved points (the blocks are
  // moved then, once a query, for the leaf kernels too); a larger node's is the axis-aligned
  // hull of its moved box (loose by up to √3, but a true bound, and it moves no point).
  float* moved = ws->moved.data();
  float* boxes = ws->box.data();
  uint32_t* stamp = ws->box_stamp.data();
  uint32_t* block_stamp = ws->block_stamp.data();
  float* block_box = ws->block_box.data();
  auto block_box_of = [&](int32_t blk) -> const float* {
    float* b = &block_box[6 * static_cast<std::size_t>(blk)];
    if (block_stamp[blk] != epoch) {
      block_stamp[blk] = epoch;
      MoveBlock(S.block(blk * kLeafSlots), r, tv, &moved[3 * kLeafSlots * static_cast<std::size_t>(blk)], b);
    }
    return b;
  };
  auto box_of = [&](int32_t sn) -> const float* {
    float* b = &boxes[6 * static_cast<std::size_t>(sn)];
    if (stamp[sn] == epoch) return b;
    stamp[sn] = epoch;
    const KdNode& n = s_nodes[static_cast<std::size_t>(sn)];
    if (n.leaf()) {
      const float* bb = block_box_of(n.begin / kLeafSlots);
      for (int i = 0; i < 6; ++i) b[i] = bb[i];
      return b;
    }
    const int32_t b0 = n.begin / kLeafSlots, b1 = n.end / kLeafSlots;
    if (b1 - b0 <= kTightBlocks) {
      for (int i = 0; i < 3; ++i) {
        b[i] = FLT_MAX;
        b[3 + i] = -FLT_MAX;
      }
      for (int32_t k = b0; k < b1; ++k) {
        const float* bb = block_box_of(k);
        for (int i = 0; i < 3; ++i) {
          b[i] = std::min(b[i], bb[i]);
          b[3 + i] = std::max(b[3 + i], bb[3 + i]);
        }
      }
      return b;
    }
    for (int i = 0; i < 3; ++i) {
      float c = tv[i], h = 0.0f;
      for (int j = 0; j < 3; ++j) {
        c += r[i][j] * 0.5f * (n.lo[j] + n.hi[j]);
        h += std::fabs(r[i][j]) * 0.5f * (n.hi[j] - n.lo[j]);
      }
      b[i] = c - h - eps;
      b[3 + i] = c + h + eps;
    }
    return b;
  };
  auto bound = [&](int32_t sn, int32_t ln) {
    const float* b = box_of(sn);
    return gap_sq(b, b + 3, ln);
  };
  auto moved_coord = [&](int32_t slot, int axis) {
    return moved[static_cast<std::size_t>(slot / kLeafSlots) * 3 * kLeafSlots + static_cast<std::size_t>(axis * kLeafSlots + slot % kLeafSlots)];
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
    const float p[3] = {moved_coord(slot, 0), moved_coord(slot, 1), moved_coord(slot, 2)};
    stack[sp++] = {gap_sq(p, p, root), root};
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
          const float dx = lx[i] - p[0], dy = ly[i] - p[1], dz = lz[i] - p[2];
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
      const float b0 = gap_sq(p, p, n.left), b1 = gap_sq(p, p, n.left + 1);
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

  OpenPair* stack = ws->open.data();
  int32_t open = 0;
  const int32_t capacity = ws->open_capacity;
  const bool timed = limits.deadline_s > 0.0;
  const auto deadline = timed ? std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                                       std::chrono::duration<double>(limits.deadline_s))
                              : std::chrono::steady_clock::time_point::max();
  const float root = bound(0, 0);
  if (root <= limit) stack[open++] = {root, 0, 0};
  bool exhausted = false;
  float frontier = 0.0f;  // the smallest open bound when the search stopped short
  auto stop_here = [&](float popped) {
    exhausted = true;
    frontier = popped;
    for (int32_t k = 0; k < open; ++k) frontier = std::min(frontier, stack[k].bound_sq);
  };
  while (open > 0) {
    const OpenPair top = stack[--open];
    if (top.bound_sq > limit) continue;
    if (ans.node_pairs >= limits.max_node_pairs ||
        (timed && (ans.node_pairs & 63) == 63 && std::chrono::steady_clock::now() > deadline)) {
      stop_here(top.bound_sq);
      break;
    }
    ++ans.node_pairs;
    const KdNode& nl = l_nodes[static_cast<std::size_t>(top.l)];
    const KdNode& ns = s_nodes[static_cast<std::size_t>(top.s)];
    if (ns.leaf() && !nl.leaf() && nl.size() <= ns.size()) {
      // L is finer than this S leaf: its box bound is now the loose one, so go on per S point,
      // depth first and nearer child first, whose bound against an L box is tight (a dense scan
      // would otherwise pair every S leaf with every L leaf within a leaf's width of it). The
      // popped pair's bound covers everything below it, so a budget spent here still leaves a
      // true lower bound.
      for (int32_t k = ns.begin; k < ns.end; ++k)
        if (!point_search(k, top.l)) {
          stop_here(top.bound_sq);
          break;
        }
      if (exhausted) break;
      continue;
    }
    if (ns.leaf() && nl.leaf()) {
      const int32_t count = ns.end - ns.begin;
      const float* mx = &moved[3 * static_cast<std::size_t>(ns.begin)];
      const float* my = mx + kLeafSlots;
      const float* mz = my + kLeafSlots;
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
    const int32_t s0 = split_s ? ns.left : top.s, s1 = split_s ? ns.left + 1 : top.s;
    const int32_t l0 = split_s ? top.l : nl.left, l1 = split_s ? top.l : nl.left + 1;
    const float b0 = bound(s0, l0), b1 = bound(s1, l1);
    if (open + 2 > capacity) {
      // The stack is full: stop here; the popped pair's bound covers its children.
      stop_here(top.bound_sq);
      break;
    }
    // The nearer child on top, so it is searched first.
    const bool near0 = b0 <= b1;
    const OpenPair p0{b0, s0, l0}, p1{b1, s1, l1};
    const OpenPair& first = near0 ? p1 : p0;
    const OpenPair& second = near0 ? p0 : p1;
    if (first.bound_sq <= limit) stack[open++] = first;
    if (second.bound_sq <= limit) stack[open++] = second;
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
