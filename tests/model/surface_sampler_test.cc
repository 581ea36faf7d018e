#include "craneguard/model/surface_sampler.h"

#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

// Distance from p to the nearest point of the surface of an axis-aligned box centred at 0.
double DistanceToBoxSurface(const Eigen::Vector3d& p, const Eigen::Vector3d& half) {
  const Eigen::Vector3d q = p.cwiseAbs() - half;
  const double outside = q.cwiseMax(0.0).norm();
  return outside > 0 ? outside : -q.maxCoeff();
}

TEST(SampleSurface, GivesExactlyNPointsOnTheSurface) {
  const Eigen::Vector3d size(1.0, 0.4, 0.2);
  const TriangleMesh box = MakeBoxMesh(size);
  for (int n : {1, 7, 1000, 2500}) {
    SamplerOptions options;
    options.num_points = n;
    const SampledSurface s = SampleSurface(box, options);
    ASSERT_EQ(s.cloud.size(), static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < s.cloud.points.cols(); ++i)
      ASSERT_LT(DistanceToBoxSurface(s.cloud.points.col(i).cast<double>(), 0.5 * size), 1e-6);
    EXPECT_NEAR(s.surface_area_m2, box.Area(), 1e-12);
  }
}

TEST(SampleSurface, IsDeterministicForASeedAndDiffersAcrossSeeds) {
  const TriangleMesh box = MakeBoxMesh({1, 1, 1});
  SamplerOptions a;
  a.num_points = 300;
  SamplerOptions b = a;
  b.seed = 2;
  EXPECT_EQ(SampleSurface(box, a).cloud.points, SampleSurface(box, a).cloud.points);
  EXPECT_NE(SampleSurface(box, a).cloud.points, SampleSurface(box, b).cloud.points);
}

TEST(SampleSurface, CoveringRadiusBoundsTheDistanceOfAnySurfacePoint) {
  const TriangleMesh box = MakeBoxMesh({1.0, 0.5, 0.25});
  const SampledSurface s = SampleSurface(box, {});
  // An even spread of 1000 points over 1.75 m² leaves every surface point within a few cm:
  // the ideal hexagonal cover has radius sqrt(A / (N · 2.598)) ≈ 0.026 m.
  EXPECT_GT(s.covering_radius_m, 0.026);
  EXPECT_LT(s.covering_radius_m, 0.045);
  // Brute-force check on an independent grid of surface points, corners included.
  double worst = 0;
  for (int face = 0; face < 6; ++face) {
    for (int i = 0; i <= 40; ++i) {
      for (int j = 0; j <= 40; ++j) {
        Eigen::Vector3d u(-0.5 + i / 40.0, -0.5 + j / 40.0, face % 2 ? 0.5 : -0.5);
        Eigen::Vector3d p;
        if (face / 2 == 0) p = Eigen::Vector3d(u.z(), u.x(), u.y());
        else if (face / 2 == 1) p = Eigen::Vector3d(u.x(), u.z(), u.y());
        else p = u;
        p = p.cwiseProduct(Eigen::Vector3d(1.0, 0.5, 0.25));
        worst = std::max(worst, (s.cloud.points.cast<double>().colwise() - p).colwise().norm().minCoeff());
      }
    }
  }
  EXPECT_LE(worst, s.covering_radius_m + 1e-9);
  EXPECT_GT(worst, 0.8 * s.covering_radius_m);  // the estimate is not wildly pessimistic
}

TEST(SampleSurface, FarthestPointSelectionBeatsPlainRandomSampling) {
  const TriangleMesh box = MakeBoxMesh({1.0, 0.5, 0.25});
  SamplerOptions fps;
  SamplerOptions random_only = fps;
  random_only.candidates_per_point = 1;  // no choice: the pool is the sample
  random_only.num_points = 4096;         // the minimum pool, all of it kept
  const double r_fps = SampleSurface(box, fps).covering_radius_m;
  // 4× the points placed at random still cover worse than FPS's 1000.
  EXPECT_LT(r_fps, SampleSurface(box, random_only).covering_radius_m);
}

TEST(SampleSurface, RejectsBadCountAndEmptyMesh) {
  const TriangleMesh box = MakeBoxMesh({1, 1, 1});
  SamplerOptions zero;
  zero.num_points = 0;
  EXPECT_THROW(SampleSurface(box, zero), ArgumentError);
  EXPECT_THROW(SampleSurface(TriangleMesh{}, {}), ArgumentError);
  TriangleMesh flat;
  flat.vertices = Eigen::Matrix3Xd::Zero(3, 3);
  flat.triangles = Eigen::Matrix3Xi(3, 1);
  flat.triangles << 0, 1, 2;
  EXPECT_THROW(SampleSurface(flat, {}), ArgumentError);
}

TEST(SampleRobot, GivesEveryCraneLinkItsCloud) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  SamplerOptions options;
  const auto clouds = SampleRobot(crane, options);
  EXPECT_EQ(clouds.size(), 8u);
  for (const auto& c : clouds) {
    EXPECT_EQ(c.surface.cloud.size(), 1000u) << c.link_name;
    EXPECT_GT(c.surface.covering_radius_m, 0.0) << c.link_name;
    EXPECT_LT(c.surface.covering_radius_m, 0.06) << c.link_name;
  }
}

}  // namespace
}  // namespace craneguard
