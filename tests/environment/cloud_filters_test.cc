#include "craneguard/environment/cloud_filters.h"

#include <random>

#include <gtest/gtest.h>

namespace craneguard {
namespace {

PointCloud RandomCloud(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud c;
  c.points.resize(3, n);
  for (int i = 0; i < n; ++i) c.points.col(i) << u(rng), u(rng), 0.1f * u(rng);
  return c;
}

TEST(ThinToMinSpacing, KeepsSpacingAndCoversEveryInputPoint) {
  const PointCloud cloud = RandomCloud(20000, 1);
  const double s = 0.03;
  const PointCloud thin = ThinToMinSpacing(cloud, s);
  ASSERT_GT(thin.size(), 100u);
  ASSERT_LT(thin.size(), cloud.size());
  for (Eigen::Index i = 0; i < thin.points.cols(); ++i)
    for (Eigen::Index j = i + 1; j < thin.points.cols(); ++j)
      ASSERT_GE((thin.points.col(i) - thin.points.col(j)).norm(), s - 1e-6);
  for (Eigen::Index i = 0; i < cloud.points.cols(); i += 7)
    ASSERT_LT((thin.points.colwise() - cloud.points.col(i)).colwise().norm().minCoeff(), s + 1e-6);
  EXPECT_EQ(ThinToMinSpacing(cloud, 0.0).size(), cloud.size());
}

TEST(HasNeighbours, RemovesIsolatedPointsAndKeepsEverySurfacePoint) {
  // A 20 x 20 patch at 5 cm spacing, three lone points 1 m above it, and a pair 2 cm apart.
  PointCloud c;
  c.points.resize(3, 400 + 5);
  for (int i = 0; i < 400; ++i) c.points.col(i) << 0.05f * static_cast<float>(i % 20), 0.05f * static_cast<float>(i / 20), 0.0f;
  c.points.col(400) << 0.2f, 0.2f, 1.0f;
  c.points.col(401) << 0.5f, 0.7f, 1.0f;
  c.points.col(402) << 3.0f, 3.0f, 3.0f;
  c.points.col(403) << 0.5f, 0.5f, 2.0f;
  c.points.col(404) << 0.5f, 0.52f, 2.0f;
  const std::vector<bool> keep = HasNeighbours(c, 0.15, 2);
  for (int i = 0; i < 400; ++i) ASSERT_TRUE(keep[static_cast<std::size_t>(i)]) << "surface point " << i;
  for (int i = 400; i < 405; ++i) EXPECT_FALSE(keep[static_cast<std::size_t>(i)]) << "point " << i;
  // One neighbour is enough with min_neighbours 1: the pair stays, the lone ones do not.
  const std::vector<bool> one = HasNeighbours(c, 0.15, 1);
  EXPECT_FALSE(one[400] || one[401] || one[402]);
  EXPECT_TRUE(one[403] && one[404]);
  // A repeated return counts as a neighbour; radius 0 is off.
  PointCloud twice;
  twice.points.resize(3, 3);
  twice.points << 1, 1, 5, 2, 2, 5, 3, 3, 5;
  EXPECT_EQ(HasNeighbours(twice, 0.1, 1), (std::vector<bool>{true, true, false}));
  EXPECT_EQ(HasNeighbours(c, 0.0, 2), std::vector<bool>(c.size(), true));
  // Fewer points than a point's neighbours can be: none has them.
  EXPECT_EQ(HasNeighbours(twice, 10.0, 5), std::vector<bool>(3, false));
}

TEST(FartherThan, RemovesPointsNearTheOtherCloud) {
  PointCloud cloud, crane;
  cloud.points.resize(3, 3);
  cloud.points << 0, 1, 2, 0, 0, 0, 0, 0, 0;
  crane.points.resize(3, 1);
  crane.points << 1.05f, 0, 0;
  const auto keep = FartherThan(cloud, crane, 0.1);
  EXPECT_EQ(keep, (std::vector<bool>{true, false, true}));
}

}  // namespace
}  // namespace craneguard
