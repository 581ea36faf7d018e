#include "craneguard/geometry/box.h"

#include <random>

#include <gtest/gtest.h>

namespace craneguard {
namespace {

Eigen::Isometry3d RandomPose(std::mt19937* rng, double spread) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(Eigen::Vector4d(n(*rng), n(*rng), n(*rng), n(*rng)).normalized()).toRotationMatrix();
  X.translation() = spread * Eigen::Vector3d(n(*rng), n(*rng), n(*rng));
  return X;
}

Aabb RandomBox(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(0.05, 1.0);
  const Eigen::Vector3d h(u(*rng), u(*rng), u(*rng));
  return {-h, h};
}

// Ground truth for box overlap: the two convex sets intersect iff no separating axis exists
// among the 15 candidates, so check the projections directly with dense corner arithmetic.
bool OverlapByProjection(const Obb& a, const Obb& b) {
  auto corners = [](const Obb& o) {
    std::vector<Eigen::Vector3d> c;
    for (int i = 0; i < 8; ++i)
      c.push_back(o.X_WF * Eigen::Vector3d(i & 1 ? o.box_F.max.x() : o.box_F.min.x(), i & 2 ? o.box_F.max.y() : o.box_F.min.y(),
                                          i & 4 ? o.box_F.max.z() : o.box_F.min.z()));
    return c;
  };
  const auto ca = corners(a), cb = corners(b);
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < 3; ++i) {
    axes.push_back(a.X_WF.linear().col(i));
    axes.push_back(b.X_WF.linear().col(i));
    for (int j = 0; j < 3; ++j) axes.push_back(a.X_WF.linear().col(i).cross(b.X_WF.linear().col(j)));
  }
  for (const auto& axis : axes) {
    if (axis.norm() < 1e-9) continue;
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (const auto& p : ca) amin = std::min(amin, p.dot(axis)), amax = std::max(amax, p.dot(axis));
    for (const auto& p : cb) bmin = std::min(bmin, p.dot(axis)), bmax = std::max(bmax, p.dot(axis));
    if (amax < bmin || bmax < amin) return false;
  }
  return true;
}

TEST(ObbsIntersect, AgreesWithProjectionOntoAllFifteenAxes) {
  std::mt19937 rng(1);
  int hits = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Obb a{RandomPose(&rng, 1.0), RandomBox(&rng)}, b{RandomPose(&rng, 1.0), RandomBox(&rng)};
    const bool expected = OverlapByProjection(a, b);
    ASSERT_EQ(ObbsIntersect(a, b), expected) << trial;
    hits += expected;
  }
  EXPECT_GT(hits, 2000);
  EXPECT_LT(hits, 18000);
}

TEST(ObbsIntersect, EdgeToEdgeSeparationNeedsTheCrossAxes) {
  // Two unit cubes rotated 45° about different axes, whose face axes all overlap but which are
  // separated along an edge-cross-edge axis.
  Obb a{Eigen::Isometry3d::Identity(), {Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5)}};
  Obb b = a;
  a.X_WF.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.X_WF.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  b.X_WF.translation() = Eigen::Vector3d(0.74, 0.74, 0);
  EXPECT_EQ(ObbsIntersect(a, b), OverlapByProjection(a, b));
  b.X_WF.translation() = Eigen::Vector3d(1.2, 1.2, 0);
  EXPECT_FALSE(ObbsIntersect(a, b));
}

TEST(OverlapBoundsInFrameOf, ContainsEveryPointInsideBothBoxes) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    const Obb a{RandomPose(&rng, 0.5), RandomBox(&rng)}, b{RandomPose(&rng, 0.5), RandomBox(&rng)};
    const Aabb region = OverlapBoundsInFrameOf(a, b);
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d p_A = a.box_F.center() + a.box_F.half_size().cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
      const Eigen::Vector3d p_B = b.X_WF.inverse() * (a.X_WF * p_A);
      if (b.box_F.Contains(p_B)) ASSERT_TRUE(region.Contains(p_A)) << trial;
    }
    if (!ObbsIntersect(a, b)) continue;
    EXPECT_TRUE((region.min.array() >= a.box_F.min.array() - 1e-12).all());
    EXPECT_TRUE((region.max.array() <= a.box_F.max.array() + 1e-12).all());
  }
}

}  // namespace
}  // namespace craneguard
