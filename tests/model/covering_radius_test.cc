#include "craneguard/model/covering_radius.h"

#include <functional>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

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

std::string ArgumentErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ArgumentError& e) {
    return e.what();
  }
  return "no error";
}

// Coordinates of 3e38 (float's largest) and a scale of 1e30 overflowed the squared distances:
// the nearest-sample search found nothing and its index was used uninitialised.
TEST(BoundCoveringRadius, AMeshOrSamplesBeyondTheReachOrNotFiniteAreArgumentErrors) {
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  const TriangleMesh unit = OneTriangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  for (const double far : {3e38, 1e30, 1e300, 1.0000001e7}) {
    const TriangleMesh mesh = OneTriangle({0, 0, 0}, {far, 0, 0}, {0, 1, 0});
    EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(mesh, Cloud({{0, 0, 0}})); }),
                AllOf(HasSubstr("vertex 1 lies"), HasSubstr("beyond the 1e+07 m a sampled mesh may reach")))
        << far;
    EXPECT_THAT(ArgumentErrorOf([&] { SampleSurface(mesh, {}); }), HasSubstr("vertex 1 lies")) << far;
  }
  TriangleMesh scaled = MakeBoxMesh({1, 1, 1});
  scaled.vertices *= 1e30;
  EXPECT_THAT(ArgumentErrorOf([&] { SampleSurface(scaled, {}); }), HasSubstr("beyond the 1e+07 m"));
  for (const double bad : {inf, nan}) {
    const TriangleMesh mesh = OneTriangle({0, 0, 0}, {1, 0, 0}, {0, bad, 0});
    EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(mesh, Cloud({{0, 0, 0}})); }), HasSubstr("vertex 2 has a coordinate that is not finite"));
    PointCloud samples = Cloud({{0, 0, 0}, {0, 0, 0}});
    samples.points(1, 1) = static_cast<float>(bad);
    EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(unit, samples); }), HasSubstr("sample 1 ("));
    EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(unit, Cloud({{0, 0, 0}}), 1e-4, bad); }), HasSubstr("known lower bound must be finite"));
  }
  EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(unit, Cloud({{3e38, 0, 0}})); }), HasSubstr("sample 0 (3e+38, 0, 0)"));
  TriangleMesh bad_index = unit;
  bad_index.triangles(2, 0) = 3;
  EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(bad_index, Cloud({{0, 0, 0}})); }),
              HasSubstr("triangle 0 names vertex 3; the mesh has vertices 0 to 2"));
  EXPECT_THAT(ArgumentErrorOf([&] { SampleSurface(bad_index, {}); }), HasSubstr("triangle 0 names vertex 3"));
  bad_index.triangles(0, 0) = -1;
  EXPECT_THAT(ArgumentErrorOf([&] { BoundCoveringRadius(bad_index, Cloud({{0, 0, 0}})); }), HasSubstr("names vertex -1"));
}

// Far from the origin the samples' float coordinates are a metre apart; the bound measures in
// double from the samples as stored and stays exact there.
TEST(BoundCoveringRadius, IsExactAtTheEdgeOfTheReach) {
  const Eigen::Vector3d o(9.9e6, -3e5, 2e5);
  const Eigen::Vector3d a = o + Eigen::Vector3d(0.3, 0.2, 0), b = o + Eigen::Vector3d(2.3, 0.2, 0), c = o + Eigen::Vector3d(0.3, 1.7, 0.4);
  const PointCloud one = Cloud({a});
  const Eigen::Vector3d s = one.points.col(0).cast<double>();
  const double exact = std::max({(a - s).norm(), (b - s).norm(), (c - s).norm()});
  const CoveringRadiusBound r = BoundCoveringRadius(OneTriangle(a, b, c), one, 1e-4);
  EXPECT_GE(r.upper_m, exact - 1e-7);
  EXPECT_LE(r.upper_m, exact + 1e-4 + 1e-6);
  EXPECT_GE(r.lower_m, exact - 1e-4 - 1e-6);
  EXPECT_LE(r.lower_m, exact + 1e-7);

  TriangleMesh box = MakeBoxMesh({4, 3, 2});
  box.vertices.colwise() += o;
  const SampledSurface sampled = SampleSurface(box, {});
  const double check = DenseCheck(box, sampled.cloud, 200000, 3);  // ~2 cm apart on the box
  EXPECT_GE(sampled.covering_radius_m, check);
  EXPECT_LE(sampled.covering_radius_m - sampled.covering_radius_lower_m, SamplerOptions{}.covering_tolerance_m + 1e-5);
  // The lower bound is a distance some point has to its truly nearest sample (a float query
  // rounded by half a metre here would find another).
  EXPECT_LE(sampled.covering_radius_lower_m, check + 0.02);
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
