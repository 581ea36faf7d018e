// The nanoflann_exact backend (the server's shipped monitor) beyond the conformance suite: brute
// force's distance to 1e-9 m on warm-started near-contact sequences over the paper's scanned cloud,
// a 10× denser one and the layouts that break median splits, where a wrong ball cull or a stale
// warm start would show as a distance too long or a pair missed.

#include <random>

#include <gtest/gtest.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/closest_pair.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/environment/scene.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "test_paths.h"

namespace craneguard {
namespace {

std::unique_ptr<DistanceBackend> Make(double margin) {
  return CreateBackend(ParseBackendConfig("distance: {backend: nanoflann_exact, margin: " + std::to_string(margin) + "}", "test"));
}

// Brute force in double: every point of `a` posed by X_BA against every point of b.
double BruteDistance(const PointCloud& b, const Eigen::Isometry3d& X_BA, const Eigen::Matrix3Xf& a) {
  PointsSoA pb, pa;
  pb.resize(b.size());
  TransformPoints(Eigen::Isometry3d::Identity(), b.points, nullptr, static_cast<int32_t>(b.size()), &pb);
  pa.resize(static_cast<std::size_t>(a.cols()));
  TransformPoints(X_BA, a, nullptr, static_cast<int32_t>(a.cols()), &pa);
  const ClosestPair p = FindClosestPair(pb.x.data(), pb.y.data(), pb.z.data(), static_cast<int32_t>(b.size()), pa.x.data(),
                                        pa.y.data(), pa.z.data(), static_cast<int32_t>(a.cols()));
  return std::sqrt(p.dist_sq);
}

struct Clouds {
  PointCloud grabber;
  std::vector<std::pair<std::string, PointCloud>> environments;
};

const Clouds& TestClouds() {
  static const Clouds c = [] {
    Clouds c;
    SamplerOptions o;
    c.grabber = SampleSurface(LoadMesh(test::SourcePath("models/hiab_xs033/meshes/grabber.stl")), o).cloud;
    const Scene scene = LoadScene(test::SourcePath("models/scenes/paper.yaml"));
    EnvironmentOptions options;
    options.processing = scene.processing;
    const PointCloud paper = BuildEnvironment(SimulateScan(scene.CombinedMesh(), scene.scanner), options, nullptr).cloud;
    c.environments.emplace_back("the paper's scan", paper);
    std::mt19937_64 rng(3);
    std::normal_distribution<float> g(0.0f, 0.01f);
    PointCloud dense;
    dense.points.resize(3, paper.points.cols() * 10);
    for (Eigen::Index i = 0; i < dense.points.cols(); ++i)
      dense.points.col(i) = paper.points.col(i % paper.points.cols()) + Eigen::Vector3f(g(rng), g(rng), g(rng));
    c.environments.emplace_back("10x denser", dense);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    PointCloud floor_box, lattice;
    floor_box.points.resize(3, 20000);
    for (Eigen::Index i = 0; i < floor_box.points.cols(); ++i)
      floor_box.points.col(i) = i % 5 ? Eigen::Vector3f(6 * u(rng), 4 * u(rng), 0.0f) : Eigen::Vector3f(3.0f, 1.5f + u(rng), 1.5f * u(rng));
    c.environments.emplace_back("a floor and a box's side", floor_box);
    lattice.points.resize(3, 8000);
    for (int i = 0; i < 8000; ++i) lattice.points.col(i) = 0.05f * Eigen::Vector3f(i % 20, i / 20 % 20, i / 400);
    c.environments.emplace_back("a voxel lattice", lattice);
    return c;
  }();
  return c;
}

// Episodes of 10 cycles, each posing a random piece of the grabber (or all of it, every 50th)
// near a random environment point and moving it 3 mm and 0.3° a cycle, so the warm start carries.
TEST(NanoflannExact, EqualsBruteForceOnWarmStartedNearContactSequences) {
  const Clouds& clouds = TestClouds();
  const double margin = 0.3;
  for (const auto& [name, env] : clouds.environments) {
    SCOPED_TRACE(name);
    std::mt19937_64 rng(env.size());
    std::uniform_int_distribution<Eigen::Index> pick_env(0, env.points.cols() - 1), pick_link(0, clouds.grabber.points.cols() - 1);
    std::uniform_real_distribution<double> clearance(-0.02, 1.2), unit(-1.0, 1.0);
    std::normal_distribution<double> g(0.0, 1.0);
    auto backend = Make(margin);
    backend->AddObject({"piece", clouds.grabber, nullptr, nullptr});
    backend->AddObject({"environment", env, nullptr, nullptr});
    backend->AddPair(0, 1);
    int within = 0, beyond = 0;
    double max_error = 0;
    for (int episode = 0; episode < 150; ++episode) {
      PointCloud piece = clouds.grabber;
      if (episode % 50 != 0) {
        piece.points.resize(3, 24);
        for (Eigen::Index i = 0; i < piece.points.cols(); ++i) piece.points.col(i) = clouds.grabber.points.col(pick_link(rng));
      }
      backend->UpdateObject(0, {"piece", piece, nullptr, nullptr});
      Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
      X_WA.linear() = Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized()).toRotationMatrix();
      const Eigen::Vector3d n = Eigen::Vector3d(unit(rng), unit(rng), std::abs(unit(rng))).normalized();
      X_WA.translation() = env.points.col(pick_env(rng)).cast<double>() + clearance(rng) * n - X_WA.linear() * piece.points.col(0).cast<double>();
      const Eigen::Vector3d step = 0.003 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
      const Eigen::Vector3d axis = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
      for (int cycle = 0; cycle < 10; ++cycle) {
        X_WA.translation() += step;
        X_WA.linear() = Eigen::AngleAxisd(0.3 * M_PI / 180, axis).toRotationMatrix() * X_WA.linear();
        PairResult r;
        backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), margin, &r);
        const double d = BruteDistance(env, X_WA, piece.points);
        if (d <= margin) {
          ++within;
          ASSERT_TRUE(r.within_margin()) << "episode " << episode << " cycle " << cycle << ": brute " << d;
          max_error = std::max(max_error, std::abs(r.distance - d));
        } else {
          ++beyond;
          EXPECT_EQ(r.status, DistanceStatus::kBeyondMargin) << "brute " << d;
        }
      }
    }
    EXPECT_LE(max_error, 1e-9);
    RecordProperty("within_" + std::to_string(env.size()), within);
    RecordProperty("beyond_" + std::to_string(env.size()), beyond);
    EXPECT_GT(within, 500) << "the draw is near contact";
    EXPECT_GT(beyond, 20) << "and crosses the margin";
  }
}

}  // namespace
}  // namespace craneguard
