// The dualtree backend's k-d tree holds any layout: every point once, leaves of at most
// kLeafSlots points and small extent, and no two children of a node whose boxes overlap — on the
// layouts that broke a median split (a floor plane with a wall or a box rising from it, collinear
// points, duplicates, a voxel lattice, a plane tilted off the axes).

#include "kd_tree.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace craneguard::internal {
namespace {

Eigen::Matrix3Xf FromPoints(const std::vector<Eigen::Vector3f>& p) {
  Eigen::Matrix3Xf m(3, static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = p[i];
  return m;
}

// A floor of `n`² points 1 cm apart at z = 0 and a wall at x = 0.5 rising 1.5 m: most of every
// node near the floor lies on one exact plane while the wall makes z its widest axis.
Eigen::Matrix3Xf FloorAndWall(int n) {
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) p.emplace_back(0.01f * i, 0.01f * j, 0.0f);
  for (int j = 0; j < n; j += 2)
    for (int k = 1; k <= 150; k += 2) p.emplace_back(0.5f, 0.01f * j, 0.01f * k);
  return FromPoints(p);
}

struct TreeFacts {
  int leaves = 0, max_leaf_points = 0, overlapping_children = 0, depth = 0;
  float max_leaf_extent = 0;  // m, the longest side of a leaf box
  std::vector<int> seen;      // how often each point is in a leaf
};

TreeFacts Examine(const KdTree& tree) {
  TreeFacts f;
  f.seen.assign(static_cast<std::size_t>(tree.size()), 0);
  const auto& nodes = tree.nodes();
  std::function<void(int32_t, int)> walk = [&](int32_t i, int depth) {
    const KdNode& n = nodes[static_cast<std::size_t>(i)];
    f.depth = std::max(f.depth, depth);
    if (n.leaf()) {
      ++f.leaves;
      f.max_leaf_points = std::max(f.max_leaf_points, n.end - n.begin);
      f.max_leaf_extent = std::max(f.max_leaf_extent, 2 * n.size());
      for (int32_t s = n.begin; s < n.end; ++s) ++f.seen[static_cast<std::size_t>(tree.original(s))];
      return;
    }
    const KdNode& a = nodes[static_cast<std::size_t>(n.left)];
    const KdNode& b = nodes[static_cast<std::size_t>(n.left + 1)];
    // Overlap: the boxes intersect with positive extent along every axis, an axis on which both
    // are flat at the same value (a common plane or line) not counting against them.
    bool overlap = true, spread = false;
    for (int k = 0; k < 3; ++k) {
      if (a.lo[k] == a.hi[k] && b.lo[k] == b.hi[k] && a.lo[k] == b.lo[k]) continue;
      spread = true;
      overlap = overlap && std::min(a.hi[k], b.hi[k]) - std::max(a.lo[k], b.lo[k]) > 0;
    }
    f.overlapping_children += overlap && spread;
    walk(n.left, depth + 1);
    walk(n.left + 1, depth + 1);
  };
  walk(0, 0);
  return f;
}

void ExpectSound(const Eigen::Matrix3Xf& points, float max_leaf_extent, const char* what) {
  const KdTree tree(points, kLeafSlots);
  const TreeFacts f = Examine(tree);
  EXPECT_TRUE(std::all_of(f.seen.begin(), f.seen.end(), [](int c) { return c == 1; })) << what << ": every point exactly once";
  EXPECT_LE(f.max_leaf_points, kLeafSlots) << what;
  EXPECT_EQ(f.overlapping_children, 0) << what << ": children whose boxes overlap in volume";
  EXPECT_LE(f.max_leaf_extent, max_leaf_extent) << what << ": a leaf spanning far more than its points need";
  EXPECT_LE(f.depth, 2 * static_cast<int>(std::ceil(std::log2(static_cast<double>(points.cols())))) + 4) << what;
}

TEST(KdTree, AFloorWithAWallRisingFromItSplitsWithoutOverlapAndWithSmallLeaves) {
  ExpectSound(FloorAndWall(200), 0.075f, "floor and wall");  // eight points 1 cm apart in a row: 0.07 m
}

// The paper's floor and box sampled on their faces, each point exactly on its face's plane (as
// `craneguard bench --layout faces` draws them): four fifths of the points share z = 0 while the
// box's 1.5 m sides make z the widest axis of every node around it. A split that sent the floor
// nowhere and fell back to halving by position gave overlapping children and leaves 1.5 m tall.
TEST(KdTree, AFloorWithABoxStandingOnItSplitsWithoutOverlapAndWithSmallLeaves) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 50000; ++i) {
    const float r = u(rng);
    if (r < 0.8f) p.emplace_back(-0.8f + 6.1f * u(rng), -2.0f + 4.6f * u(rng), 0.0f);  // floor
    else if (r < 0.83f) p.emplace_back(2.8f + u(rng), -0.5f + u(rng), 1.5f);           // top
    else if (r < 0.875f) p.emplace_back(2.8f, -0.5f + u(rng), 1.5f * u(rng));          // sides
    else if (r < 0.92f) p.emplace_back(3.8f, -0.5f + u(rng), 1.5f * u(rng));
    else if (r < 0.965f) p.emplace_back(2.8f + u(rng), -0.5f, 1.5f * u(rng));
    else p.emplace_back(2.8f + u(rng), 0.5f, 1.5f * u(rng));
  }
  ExpectSound(FromPoints(p), 0.25f, "floor and box");  // ~1400 points a square metre: 8 span ~0.1 m
}

TEST(KdTree, CollinearDuplicatedLatticeAndTiltedLayoutsSplitSoundly) {
  std::vector<Eigen::Vector3f> line, dup, lattice, tilted;
  for (int i = 0; i < 5000; ++i) line.emplace_back(0.001f * i, 2.0f, 1.0f);
  for (int i = 0; i < 3000; ++i) dup.emplace_back(1.0f, 1.0f, 1.0f);  // one point, 3000 times
  for (int i = 0; i < 500; ++i) dup.emplace_back(1.0f + 0.01f * i, 1.0f, 1.0f);
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      for (int k = 0; k < 30; ++k) lattice.emplace_back(0.05f * i, 0.05f * j, 0.05f * k);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  for (int i = 0; i < 20000; ++i) {
    const float x = u(rng), y = u(rng);
    tilted.emplace_back(x, y, 0.3f * x + 0.1f * y);
  }
  ExpectSound(FromPoints(line), 0.0075f, "collinear");
  ExpectSound(FromPoints(lattice), 0.2f, "voxel lattice");
  ExpectSound(FromPoints(tilted), 0.5f, "tilted plane");
  // Identical points may share boxes (nothing separates them); the rest must not.
  const KdTree tree(FromPoints(dup), kLeafSlots);
  const TreeFacts f = Examine(tree);
  EXPECT_TRUE(std::all_of(f.seen.begin(), f.seen.end(), [](int c) { return c == 1; }));
  EXPECT_LE(f.max_leaf_points, kLeafSlots);
  EXPECT_LE(f.max_leaf_extent, 0.075f) << "duplicates";
}

}  // namespace
}  // namespace craneguard::internal
