#include "model/farthest_points.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>

namespace craneguard::internal {
namespace {

// The plain O(count × candidates) loop the blocked selection must equal bit for bit.
FarthestPoints PlainFarthestPoints(const std::vector<Eigen::Vector3d>& candidates, std::size_t count) {
  FarthestPoints out;
  std::vector<double> dist_sq(candidates.size(), std::numeric_limits<double>::infinity());
  std::size_t pick = 0;
  for (std::size_t k = 0; k < count; ++k) {
    out.picks.push_back(pick);
    const Eigen::Vector3d chosen = candidates[pick];
    std::size_t next = 0;
    double farthest = -1.0;
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      const double d = (candidates[c] - chosen).squaredNorm();
      if (d < dist_sq[c]) dist_sq[c] = d;
      if (dist_sq[c] > farthest) { farthest = dist_sq[c]; next = c; }
    }
    pick = next;
    out.last_farthest_sq = farthest;
  }
  return out;
}

void ExpectSameAsPlain(const std::vector<Eigen::Vector3d>& candidates, std::size_t count, const std::string& what) {
  const FarthestPoints plain = PlainFarthestPoints(candidates, count);
  const FarthestPoints blocked = SelectFarthestPoints(candidates, count);
  ASSERT_EQ(blocked.picks, plain.picks) << what;
  EXPECT_EQ(blocked.last_farthest_sq, plain.last_farthest_sq) << what;
}

TEST(FarthestPoints, EqualsThePlainLoopBitForBitOnEveryKindOfPool) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto random_pool = [&](std::size_t n, const Eigen::Vector3d& scale) {
    std::vector<Eigen::Vector3d> p(n);
    for (auto& x : p) x = Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(scale);
    return p;
  };
  ExpectSameAsPlain(random_pool(5000, {1, 1, 1}), 1000, "a cube");
  ExpectSameAsPlain(random_pool(5000, {3, 0.2, 0.0}), 1000, "a flat plate");
  ExpectSameAsPlain(random_pool(3000, {2, 0, 0}), 3000, "a line, every candidate picked");
  ExpectSameAsPlain(random_pool(40, {1, 1, 1}), 40, "fewer candidates than a block");

  // Ties everywhere: a coarse grid with every point repeated, so many candidates share a distance
  // and the first one in the input must win, as in the plain loop.
  std::vector<Eigen::Vector3d> grid;
  for (int rep = 0; rep < 3; ++rep)
    for (int x = 0; x < 12; ++x)
      for (int y = 0; y < 12; ++y)
        for (int z = 0; z < 6; ++z) grid.emplace_back(0.1 * x, 0.1 * y, 0.1 * z);
  std::shuffle(grid.begin(), grid.end(), rng);
  ExpectSameAsPlain(grid, 900, "a repeated grid");
  ExpectSameAsPlain(std::vector<Eigen::Vector3d>(500, Eigen::Vector3d(1, 2, 3)), 20, "one point 500 times");

  // Clusters far apart (the case the blocks speed up most, and where a wrong skip would show).
  std::vector<Eigen::Vector3d> clusters;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d centre(100.0 * (c & 1), 100.0 * ((c >> 1) & 1), 100.0 * (c >> 2));
    for (const auto& p : random_pool(700, {0.5, 0.5, 0.5})) clusters.push_back(centre + p);
  }
  ExpectSameAsPlain(clusters, 2000, "eight far clusters");
}

}  // namespace
}  // namespace craneguard::internal
