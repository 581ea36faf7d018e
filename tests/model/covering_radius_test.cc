#include "craneguard/model/covering_radius.h"

#include <random>

#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TriangleMesh OneTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  TriangleMesh m;
  m.vertices.resize(3, 3);
  m.vertices << a, b, c;
  m.triangles.resize(3, 1);
  m.triangles << 0, 1, 2;
  return m;
}

PointCloud Cloud(std::initializer_list<Eigen::Vector3d> points) {
  PointCloud c;
  c.points.resize(3, static_cast<Eigen::Index>(points.size()));
  Eigen::Index i = 0;
  for (const auto& p : points) c.points.col(i++) = p.cast<float>();
  return c;
}

// The largest nearest-sample distance over `n` uniform surface points (an independent check).
double DenseCheck(const TriangleMesh& mesh, const PointCloud& samples, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> cumulative;
  double total = 0;
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.triangles(0, t)), b = mesh.vertices.col(mesh.triangles(1, t)),
                          c = mesh.vertices.col(mesh.triangles(2, t));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  const Eigen::MatrixXd s = samples.points.cast<double>();
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const auto t = std::min<Eigen::Index>(std::upper_bound(cumulative.begin(), cumulative.end(), u(rng) * total) - cumulative.begin(),
                                          mesh.triangles.cols() - 1);
    double x = u(rng), y = u(rng);
    if (x + y > 1) { x = 1 - x; y = 1 - y; }
    const Eigen::Vector3d a = mesh.vertices.col(mesh.triangles(0, t)), b = mesh.vertices.col(mesh.triangles(1, t)),
                          c = mesh.vertices.col(mesh.triangles(2, t));
    const Eigen::Vector3d p = a + x * (b - a) + y * (c - a);
    worst = std::max(worst, (s.colwise() - p).colwise().squaredNorm().minCoeff());
  }
  return std::sqrt(worst);
}

TEST(BoundCoveringRadius, EquilateralTriangleSampledAtItsCornersHasTheCircumradius) {
  // The farthest point from all three corners is the centre, at side / sqrt(3).
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0.5, std::sqrt(3.0) / 2, 0);
  const CoveringRadiusBound r = BoundCoveringRadius(OneTriangle(a, b, c), Cloud({a, b, c}), 1e-4);
  const double exact = 1 / std::sqrt(3.0);
  EXPECT_GE(r.upper_m, exact - 1e-7);
  EXPECT_LE(r.upper_m, exact + 1e-4 + 1e-6);
  EXPECT_LE(r.lower_m, exact + 1e-7);
  EXPECT_GE(r.lower_m, exact - 1e-4 - 1e-6);
}

TEST(BoundCoveringRadius, OneSampleAtACornerIsCoveredToTheFarthestCorner) {
  const Eigen::Vector3d a(0, 0, 0), b(2, 0, 0), c(0, 1, 0);
  const CoveringRadiusBound r = BoundCoveringRadius(OneTriangle(a, b, c), Cloud({a}), 1e-4);
  EXPECT_NEAR(r.upper_m, 2.0, 1e-6);
}

TEST(BoundCoveringRadius, RejectsNoSamplesAndBadTolerance) {
  const TriangleMesh t = OneTriangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  EXPECT_THROW(BoundCoveringRadius(t, PointCloud{}), ArgumentError);
  EXPECT_THROW(BoundCoveringRadius(t, Cloud({{0, 0, 0}}), 0.0), ArgumentError);
}

// A held-out robot the sampler was not tuned on: a dense check sample finds points farther from
// the samples than an estimated radius would allow. The proven radius is never exceeded, and is tight.
TEST(BoundCoveringRadius, HoldsOnTheHeldOutRobotsLinksAgainstADenseCheck) {
  CG_SKIP_WITHOUT_TESTDATA();
  for (const char* name : {"forearm", "wrist1", "shoulder"}) {
    const TriangleMesh mesh =
        LoadMesh(test::Ur5Root() + "/robots/ur_description/meshes/ur5/collision/" + std::string(name) + ".stl");
    const SampledSurface s = SampleSurface(mesh, {});
    const double check = DenseCheck(mesh, s.cloud, 150000, 7);
    EXPECT_GE(s.covering_radius_m, check) << name;
    EXPECT_GE(s.covering_radius_m, s.covering_radius_lower_m) << name;
    EXPECT_LE(s.covering_radius_m - s.covering_radius_lower_m, SamplerOptions{}.covering_tolerance_m + 1e-5) << name;
    EXPECT_LT(s.covering_radius_m, check + 0.003) << name;  // tight: a dense check comes close
  }
}

TEST(BoundCoveringRadius, HoldsOnTheCranesGrabber) {
  const TriangleMesh mesh = LoadMesh(test::SourcePath("models/hiab_xs033/meshes/grabber.stl"));
  const SampledSurface s = SampleSurface(mesh, {});
  const double check = DenseCheck(mesh, s.cloud, 150000, 3);
  EXPECT_GE(s.covering_radius_m, check);
  EXPECT_LT(s.covering_radius_m, check + 0.003);
}

}  // namespace
}  // namespace craneguard
