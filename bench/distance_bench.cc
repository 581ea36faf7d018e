// Google Benchmark programs for the hot paths: the closest-pair kernel and one grabber-vs-
// environment query per backend. The whole-cycle workload is `craneguard bench`.

#include <benchmark/benchmark.h>

#include <map>
#include <random>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/closest_pair.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "tools/nanoflann_baseline.h"

namespace craneguard {
namespace {

PointCloud Sample(const TriangleMesh& mesh, int n) {
  SamplerOptions o;
  o.num_points = n;
  return SampleSurface(mesh, o).cloud;
}

void BM_ClosestPairKernel(benchmark::State& state) {
  const int na = 1000, nb = static_cast<int>(state.range(0));
  PointsSoA a, b;
  a.resize(static_cast<std::size_t>(na));
  b.resize(static_cast<std::size_t>(nb));
  const Eigen::Matrix3Xf pa = Eigen::Matrix3Xf::Random(3, na), pb = Eigen::Matrix3Xf::Random(3, nb);
  TransformPoints(Eigen::Isometry3d::Identity(), pa, nullptr, na, &a);
  TransformPoints(Eigen::Isometry3d::Identity(), pb, nullptr, nb, &b);
  for (auto _ : state) benchmark::DoNotOptimize(FindClosestPair(a.x.data(), a.y.data(), a.z.data(), na, b.x.data(), b.y.data(), b.z.data(), nb));
  state.SetItemsProcessed(state.iterations() * na * nb);
}
BENCHMARK(BM_ClosestPairKernel)->Arg(1000)->Arg(5500);

// The grabber 0.2 m above a floor patch with a box beside it (5 500 points), at 1×, 10× and 100×
// that density (copies jittered by 1 cm, as `craneguard bench` makes them): the query the
// paper's cycle is made of. `craneguard bench` has the scanned scene, pose sequences and p99s.
const PointCloud& Environment(int density) {
  static std::map<int, PointCloud> made;
  auto it = made.find(density);
  if (it != made.end()) return it->second;
  PointCloud floor = Sample(MakeBoxMesh({4.0, 4.0, 0.02}), 3000), box = Sample(MakeBoxMesh({1.0, 1.0, 1.5}), 2500);
  box.points.row(2).array() += 0.75f;
  box.points.row(1).array() += 1.0f;
  const Eigen::Index n = floor.points.cols() + box.points.cols();
  PointCloud e;
  e.points.resize(3, n * density);
  e.points.leftCols(n) << floor.points, box.points;
  std::mt19937_64 rng(7);
  std::normal_distribution<float> jitter(0.0f, 0.01f);
  for (int c = 1; c < density; ++c)
    for (Eigen::Index i = 0; i < n; ++i)
      e.points.col(c * n + i) = e.points.col(i) + Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng));
  return made.emplace(density, std::move(e)).first->second;
}

void BM_GrabberQuery(benchmark::State& state, const char* backend) {
  static const PointCloud grabber = Sample(LoadMesh(CRANEGUARD_SOURCE_DIR "/models/hiab_xs033/meshes/grabber.stl"), 1000);
  const PointCloud& env = Environment(static_cast<int>(state.range(0)));
  tools::RegisterNanoflannBaseline();
  auto b = CreateBackend(ParseBackendConfig(std::string("distance: {backend: ") + backend + ", margin: 0.3}", "bench"));
  b->AddObject({"grabber", grabber, nullptr, nullptr});
  b->AddObject({"env", env, nullptr, nullptr});
  b->AddPair(0, 1);
  Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
  X_WA.translation() << 0.0, 0.2, 1.2;
  PairResult r;
  for (auto _ : state) {
    b->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &r);
    benchmark::DoNotOptimize(r.distance);
  }
  state.counters["env_points"] = static_cast<double>(env.size());
}
#define CRANEGUARD_DENSITIES ->Arg(1)->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond)
BENCHMARK_CAPTURE(BM_GrabberQuery, dualtree, "dualtree") CRANEGUARD_DENSITIES;
BENCHMARK_CAPTURE(BM_GrabberQuery, eobb, "eobb") CRANEGUARD_DENSITIES;
BENCHMARK_CAPTURE(BM_GrabberQuery, eobb_refined, "eobb_refined") CRANEGUARD_DENSITIES;
BENCHMARK_CAPTURE(BM_GrabberQuery, brute, "brute") CRANEGUARD_DENSITIES;
BENCHMARK_CAPTURE(BM_GrabberQuery, fcl_points, "fcl, mode: points") CRANEGUARD_DENSITIES;
BENCHMARK_CAPTURE(BM_GrabberQuery, nanoflann, "nanoflann") CRANEGUARD_DENSITIES;

}  // namespace
}  // namespace craneguard

BENCHMARK_MAIN();
