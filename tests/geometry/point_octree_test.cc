#include "craneguard/geometry/point_octree.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

namespace craneguard {
namespace {

TEST(PointOctree, BoxQueryReturnsExactlyThePointsInside) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  PointCloud cloud;
  cloud.points.resize(3, 5000);
  for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) cloud.points.col(i) << u(rng), u(rng), 0.2f * u(rng);
  for (int leaf : {1, 4, 16, 64}) {
    const PointOctree tree(cloud, leaf);
    ASSERT_EQ(tree.size(), 5000u);
    // The reordering is a permutation that keeps every point.
    for (Eigen::Index i = 0; i < 5000; ++i)
      ASSERT_EQ(tree.points().col(i), cloud.points.col(tree.original_index()[static_cast<std::size_t>(i)]));
    std::vector<int32_t> out(5000);
    for (int q = 0; q < 200; ++q) {
      Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
      const Aabb box{a.cwiseMin(b), a.cwiseMax(b)};
      const int n = tree.QueryBox(box, out.data(), static_cast<int>(out.size()));
      std::vector<int32_t> got;
      for (int k = 0; k < n; ++k) got.push_back(tree.original_index()[static_cast<std::size_t>(out[static_cast<std::size_t>(k)])]);
      std::sort(got.begin(), got.end());
      std::vector<int32_t> expected;
      for (Eigen::Index i = 0; i < 5000; ++i)
        if (box.Contains(cloud.points.col(i).cast<double>())) expected.push_back(static_cast<int32_t>(i));
      ASSERT_EQ(got, expected) << "leaf " << leaf << " query " << q;
    }
  }
}

TEST(PointOctree, HandlesDuplicatesEmptyCloudsAndCapacity) {
  PointCloud same;
  same.points = Eigen::Matrix3Xf::Ones(3, 100);
  const PointOctree tree(same, 4);
  std::vector<int32_t> out(100);
  EXPECT_EQ(tree.QueryBox({Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(2)}, out.data(), 100), 100);
  EXPECT_EQ(tree.QueryBox({Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(2)}, out.data(), 10), 10);
  EXPECT_EQ(PointOctree(PointCloud{}).QueryBox({Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()}, out.data(), 100), 0);
}

}  // namespace
}  // namespace craneguard
