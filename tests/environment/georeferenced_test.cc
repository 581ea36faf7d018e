// A terrain scan in UTM coordinates, through the reader, the environment pipeline and the
// distance backends, against a brute force in double on the file's own numbers: the distance and
// the closest points must be right to the millimetre (float world coordinates would be ~0.5 m off).

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/environment.h"
#include "craneguard/model/surface_sampler.h"
#include "test_paths.h"

namespace craneguard {
namespace {

constexpr double kE0 = 512345.6789, kN0 = 6712345.4321;  // UTM zone 32N, m

// Writes a 40 m × 40 m terrain patch (rolling, 0.5 m grid, 0.1 mm digits) and returns the
// coordinates exactly as the file holds them.
Eigen::Matrix3Xd WriteTerrain(const std::string& path) {
  std::ofstream out(path);
  std::vector<double> xyz;
  for (int i = 0; i < 80; ++i) {
    for (int j = 0; j < 80; ++j) {
      char line[128];
      std::snprintf(line, sizeof line, "%.4f %.4f %.4f\n", kE0 + 0.5 * i + 0.0123 * std::sin(j), kN0 + 0.5 * j,
                    87.1234 + 0.8 * std::sin(0.15 * i) * std::cos(0.11 * j));
      out << line;
      std::istringstream back(line);
      double x, y, z;
      back >> x >> y >> z;
      xyz.insert(xyz.end(), {x, y, z});
    }
  }
  return Eigen::Map<const Eigen::Matrix3Xd>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
}

TEST(Georeferenced, UtmTerrainDistancesEqualADoubleBruteForceToTheMillimetre) {
  const std::string dir = test::TempDir("utm_terrain");
  const Eigen::Matrix3Xd terrain_W = WriteTerrain(dir + "/terrain.xyz");

  EnvironmentOptions options;
  options.processing.working_area = UnboundedArea();
  options.processing.min_spacing = 0;  // every point, so the brute force sees the same set
  options.build_octomap = false;
  EnvironmentReport report;
  const EnvironmentModel env = LoadEnvironment(dir + "/terrain.xyz", options, &report);
  ASSERT_EQ(env.cloud.size(), static_cast<std::size_t>(terrain_W.cols()));
  ASSERT_TRUE(env.cloud.has_local_origin());
  // What float world coordinates would have kept: centimetres off, so this test can tell.
  EXPECT_GT((terrain_W.cast<float>().cast<double>() - terrain_W).colwise().norm().maxCoeff(), 0.01);
  EXPECT_LT((env.bounds.min - terrain_W.rowwise().minCoeff()).norm(), 1e-4);
  EXPECT_LT((env.bounds.max - terrain_W.rowwise().maxCoeff()).norm(), 1e-4);

  // A 0.8 m ball hovering over the terrain at several places, posed in UTM.
  SamplerOptions sampling;
  sampling.num_points = 400;
  const PointCloud ball = SampleSurface(MakeSphereMesh(0.4), sampling).cloud;
  for (const std::string backend_name : {"brute", "eobb"}) {
    auto backend = CreateBackend(ParseBackendConfig("distance: {backend: " + backend_name + ", margin: 1.5}", "test"));
    const ObjectId a = backend->AddObject({"ball", ball, nullptr, nullptr});
    const ObjectId b = backend->AddObject({"terrain", env.cloud, nullptr, nullptr});
    const PairId pair = backend->AddPair(a, b);
    for (const Eigen::Vector2d xy : {Eigen::Vector2d(7.3, 6.1), Eigen::Vector2d(21.05, 30.2), Eigen::Vector2d(33.3, 3.3)}) {
      // About 0.5 m above the terrain there (its height formula, WriteTerrain's).
      const Eigen::Vector3d offset(xy.x(), xy.y(), 87.1234 + 0.8 * std::sin(0.15 * xy.x() / 0.5) * std::cos(0.11 * xy.y() / 0.5) + 0.9);
      Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
      X_WA.translation() = Eigen::Vector3d(kE0, kN0, 0) + offset;
      PairResult r;
      backend->ComputeDistance(pair, X_WA, env.cloud.X_W_local, 1.5, &r);
      ASSERT_EQ(r.status, DistanceStatus::kWithinMargin) << backend_name << " at " << offset.transpose();
      // The reference: every ball point in W against every file point, all in double.
      const Eigen::Matrix3Xd ball_W = X_WA * ball.points.cast<double>();
      double best = std::numeric_limits<double>::infinity();
      for (Eigen::Index i = 0; i < ball_W.cols(); ++i)
        best = std::min(best, (terrain_W.colwise() - ball_W.col(i)).colwise().norm().minCoeff());
      EXPECT_NEAR(r.distance, best, 1e-3) << backend_name;
      // The closest points are world points: on the terrain file and on the ball, to the millimetre.
      EXPECT_LT((terrain_W.colwise() - r.p_WCb).colwise().norm().minCoeff(), 1e-3) << backend_name;
      EXPECT_LT((ball_W.colwise() - r.p_WCa).colwise().norm().minCoeff(), 1e-3) << backend_name;
      EXPECT_NEAR((r.p_WCa - r.p_WCb).norm(), best, 1e-3) << backend_name;
    }
  }
}

TEST(Georeferenced, FiltersAndVoxelsWorkInWorldCoordinates) {
  const std::string dir = test::TempDir("utm_filters");
  const Eigen::Matrix3Xd terrain_W = WriteTerrain(dir + "/terrain.xyz");
  EnvironmentOptions options;
  // A working area in UTM: the western half of the patch.
  options.processing.working_area = {Eigen::Vector3d(kE0 - 1, kN0 - 1, 0), Eigen::Vector3d(kE0 + 19.9, kN0 + 50, 200)};
  options.processing.min_spacing = 0;
  EnvironmentReport report;
  const EnvironmentModel env = LoadEnvironment(dir + "/terrain.xyz", options, &report);
  std::size_t inside = 0;
  for (Eigen::Index i = 0; i < terrain_W.cols(); ++i) inside += options.processing.working_area.Contains(terrain_W.col(i));
  EXPECT_EQ(report.in_working_area, inside);
  EXPECT_EQ(report.outside_working_area, terrain_W.cols() - inside);
  EXPECT_EQ(env.cloud.size(), inside);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(env.cloud.size()); ++i)
    ASSERT_TRUE(options.processing.working_area.Contains(env.cloud.PointInW(i))) << i;
  // The occupied voxels of the map, built in the local frame, sit on the terrain in W.
  options.cloud_source = EnvironmentCloudSource::kOccupiedVoxels;
  options.processing.octomap_resolution = 0.25;
  const EnvironmentModel voxels = LoadEnvironment(dir + "/terrain.xyz", options, &report);
  ASSERT_GT(voxels.cloud.size(), 0u);
  EXPECT_TRUE(report.voxelized);
  EXPECT_DOUBLE_EQ(report.map_resolution, 0.25);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(voxels.cloud.size()); i += 7) {
    const Eigen::Vector3d c = voxels.cloud.PointInW(i);
    ASSERT_TRUE(options.processing.working_area.Contains(c));
    // A voxel centre is within half a voxel diagonal of some terrain point.
    EXPECT_LT((terrain_W.colwise() - c).colwise().norm().minCoeff(), 0.25 * std::sqrt(3.0) / 2 + 1e-3);
  }
}

}  // namespace
}  // namespace craneguard
