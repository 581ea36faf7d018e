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
