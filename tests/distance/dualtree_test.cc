// The dualtree backend beyond the shared conformance suite: exact against brute force at scale
// (10⁵ seeded near-contact queries on the paper's clouds and a 55k cloud), a work budget that
// cuts a query short with a guaranteed lower bound, and its configuration errors.

#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/closest_pair.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/environment/scene.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/server/protocol.h"
#include "craneguard/sim/scenario.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::unique_ptr<DistanceBackend> Make(const std::string& spec, double margin) {
  return CreateBackend(ParseBackendConfig("distance: {" + spec + ", margin: " + std::to_string(margin) + "}", "test"));
}

PointCloud Grabber() {
  SamplerOptions o;
  return SampleSurface(LoadMesh(test::SourcePath("models/hiab_xs033/meshes/grabber.stl")), o).cloud;
}

// The paper's environment: its scene scanned and filtered (~5500 points).
const PointCloud& PaperEnvironment() {
  static const PointCloud cloud = [] {
    const Scene scene = LoadScene(test::SourcePath("models/scenes/paper.yaml"));
    EnvironmentOptions options;
    options.processing = scene.processing;
    return BuildEnvironment(SimulateScan(scene.CombinedMesh(), scene.scanner), options, nullptr).cloud;
  }();
  return cloud;
}

// k× denser: k − 1 jittered copies of every point (σ 1 cm), as `craneguard bench` makes them.
PointCloud Denser(const PointCloud& cloud, int k, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0.0f, 0.01f);
  PointCloud out;
  out.points.resize(3, cloud.points.cols() * k);
  for (int c = 0; c < k; ++c)
    for (Eigen::Index i = 0; i < cloud.points.cols(); ++i)
      out.points.col(c * cloud.points.cols() + i) =
          cloud.points.col(i) + (c == 0 ? Eigen::Vector3f::Zero() : Eigen::Vector3f(g(rng), g(rng), g(rng)));
  return out;
}

Eigen::Matrix3d RandomRotation(std::mt19937_64* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Eigen::Quaterniond(Eigen::Vector4d(g(*rng), g(*rng), g(*rng), g(*rng)).normalized()).toRotationMatrix();
}

// Exact closest distance by brute force: every point of `a` (posed by X_BA into B's frame)
// against every point of b, in double.
struct Truth {
  PointsSoA b;
  explicit Truth(const PointCloud& cloud) {
    b.resize(cloud.size());
    TransformPoints(Eigen::Isometry3d::Identity(), cloud.points, nullptr, static_cast<int32_t>(cloud.size()), &b);
  }
  double Distance(const Eigen::Isometry3d& X_BA, const Eigen::Matrix3Xf& a, PointsSoA* scratch) const {
    scratch->resize(static_cast<std::size_t>(a.cols()));
    TransformPoints(X_BA, a, nullptr, static_cast<int32_t>(a.cols()), scratch);
    const ClosestPair p = FindClosestPair(b.x.data(), b.y.data(), b.z.data(), static_cast<int32_t>(b.size()),
                                          scratch->x.data(), scratch->y.data(), scratch->z.data(),
                                          static_cast<int32_t>(a.cols()));
    return std::sqrt(p.dist_sq);
  }
};

// Queries on the paper's cloud and on the 55k cloud: 10⁵ in all.
#if defined(__SANITIZE_ADDRESS__)
constexpr int kScale = 10;  // ASan: a tenth; the release preset runs the full 10⁵
#else
constexpr int kScale = 1;
#endif
constexpr int kPaperQueries = 70000 / kScale, kDenseQueries = 30000 / kScale;

// 10⁵ seeded near-contact queries against brute force. Brute force over a whole 1000-point link
// is 5.5–55 M distances a query, too slow for 10⁵ queries in CI; so each episode poses a seeded
// random piece of the grabber (4–16 points on the paper cloud, 2–8 on the 55k one; its own object:
// a true brute-force check, every point against every environment point), moved 3 mm and 0.3° a
// cycle for 10 cycles, so the warm start is exercised; every 500th episode on the paper cloud
// poses the whole grabber.
TEST(DualTree, EqualsBruteForceOnTenToTheFiveNearContactQueries) {
  const double margin = 0.3;
  const PointCloud grabber = Grabber();
  const PointCloud& paper = PaperEnvironment();
  ASSERT_GT(paper.size(), 4000u);
  const PointCloud dense = Denser(paper, 10, 5);
  int total = 0;
  for (const PointCloud* env : {&paper, &dense}) {
    const bool dense_cloud = env == &dense;
    const int queries_wanted = dense_cloud ? kDenseQueries : kPaperQueries;
    const Truth truth(*env);
    std::mt19937_64 rng(env->size());
    std::uniform_int_distribution<Eigen::Index> pick_env(0, env->points.cols() - 1);
    std::uniform_int_distribution<Eigen::Index> pick_link(0, grabber.points.cols() - 1);
    std::uniform_int_distribution<int> piece_size(dense_cloud ? 2 : 4, dense_cloud ? 8 : 16);
    std::uniform_real_distribution<double> clearance(-0.02, 0.45), unit(-1.0, 1.0);
    int within = 0, beyond = 0, false_negatives = 0, queries = 0;
    double max_error = 0;
    PointsSoA scratch;
    // One backend per cloud (its tree built once); each episode's piece replaces object 0.
    auto backend = Make("backend: dualtree", margin);
    backend->AddObject({"piece", grabber, nullptr, nullptr});
    backend->AddObject({"environment", *env, nullptr, nullptr});
    backend->AddPair(0, 1);
    for (int episode = 0; queries < queries_wanted; ++episode) {
      PointCloud piece;
      if (!dense_cloud && episode % 500 == 0) {
        piece = grabber;
      } else {
        piece.points.resize(3, piece_size(rng));
        for (Eigen::Index i = 0; i < piece.points.cols(); ++i) piece.points.col(i) = grabber.points.col(pick_link(rng));
      }
      backend->UpdateObject(0, {"piece", piece, nullptr, nullptr});
      // Put a random point of the piece near a random environment point, from above or the side.
      Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
      X_WA.linear() = RandomRotation(&rng);
      Eigen::Vector3d n(unit(rng), unit(rng), std::abs(unit(rng)));
      n.normalize();
      const Eigen::Vector3d e = env->points.col(pick_env(rng)).cast<double>();
      const Eigen::Vector3d p = piece.points.col(episode % piece.points.cols()).cast<double>();
      X_WA.translation() = e + clearance(rng) * n - X_WA.linear() * p;
      const Eigen::Vector3d step(unit(rng), unit(rng), unit(rng));
      const Eigen::Vector3d axis = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
      for (int cycle = 0; cycle < 10 && queries < queries_wanted; ++cycle, ++queries) {
        X_WA.translation() += 0.003 * step.normalized();
        X_WA.linear() = Eigen::AngleAxisd(0.005, axis).toRotationMatrix() * X_WA.linear();
        PairResult r;
        backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), margin, &r);
        const double d = truth.Distance(X_WA, piece.points, &scratch);
        if (d <= margin) {
          ++within;
          if (!r.within_margin()) {
            ++false_negatives;
            ADD_FAILURE() << "false negative: brute " << d << " m, dualtree " << ToString(r.status) << " " << r.distance;
          } else {
            max_error = std::max(max_error, std::abs(r.distance - d));
          }
        } else {
          ++beyond;
          EXPECT_EQ(r.status, DistanceStatus::kBeyondMargin) << d;
        }
      }
    }
    total += queries;
    EXPECT_EQ(false_negatives, 0) << env->size() << " points";
    EXPECT_LE(max_error, 1e-9) << env->size() << " points";
    EXPECT_GT(within, queries / 2) << "the draw is near contact";
    EXPECT_GT(beyond, queries / 1000) << "and crosses the margin";
    RecordProperty("queries_" + std::to_string(env->size()), queries);
  }
  EXPECT_GE(total, kPaperQueries + kDenseQueries);
}

// The build splits at a sampled median: clouds where that median cannot split (every point the
// same, most points the same, every point on one line or one plane, a floor with a box standing on
// it, a voxel lattice) still give brute force's distance, to the bit.
TEST(DualTree, DegenerateCloudsEqualBruteForce) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::vector<std::pair<std::string, PointCloud>> clouds;
  auto make = [&](const std::string& name, int n, auto point) {
    PointCloud c;
    c.points.resize(3, n);
    for (int i = 0; i < n; ++i) c.points.col(i) = point(i);
    clouds.emplace_back(name, c);
  };
  make("one point 3000 times", 3000, [](int) { return Eigen::Vector3f(0.5f, -0.2f, 0.1f); });
  make("most points equal", 3000, [&](int i) {
    return i % 50 == 0 ? Eigen::Vector3f(unit(rng), unit(rng), unit(rng)) : Eigen::Vector3f(0.1f, 0.1f, 0.1f);
  });
  make("a line", 3000, [&](int) { return Eigen::Vector3f(unit(rng), 0.0f, 0.0f); });
  make("a plane with repeated rows", 3000, [&](int i) { return Eigen::Vector3f(0.01f * (i % 7), unit(rng), 0.0f); });
  // Most points on one exact plane while a box's side makes z the widest axis (a floor and a box
  // sampled on their faces), and voxel centres: every coordinate one of a few values.
  make("a floor and a box", 6000, [&](int i) {
    if (i % 4 != 0) return Eigen::Vector3f(unit(rng), unit(rng), 0.0f);
    return Eigen::Vector3f(i % 8 == 0 ? 0.3f : 0.5f, 0.2f * unit(rng), 0.75f + 0.75f * unit(rng));
  });
  make("a voxel lattice", 4096, [](int i) { return Eigen::Vector3f(0.05f * (i % 16), 0.05f * (i / 16 % 16), 0.05f * (i / 256)); });
  const double margin = 0.5;
  std::uniform_real_distribution<double> offset(-0.3, 0.3);
  for (const auto& [name, env] : clouds) {
    SCOPED_TRACE(name);
    const Truth truth(env);
    PointCloud piece;
    piece.points.resize(3, 40);
    for (int i = 0; i < 40; ++i) piece.points.col(i) = 0.05f * Eigen::Vector3f(unit(rng), unit(rng), unit(rng));
    auto backend = Make("backend: dualtree", margin);
    backend->AddObject({"piece", piece, nullptr, nullptr});
    backend->AddObject({"environment", env, nullptr, nullptr});
    backend->AddPair(0, 1);
    PointsSoA scratch;
    int within = 0;
    for (int q = 0; q < 300; ++q) {
      Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
      X_WA.linear() = RandomRotation(&rng);
      X_WA.translation() = env.points.col(q % env.points.cols()).cast<double>() +
                           Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
      PairResult r;
      backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), margin, &r);
      const double d = truth.Distance(X_WA, piece.points, &scratch);
      if (d <= margin) {
        ++within;
        ASSERT_TRUE(r.within_margin()) << "query " << q << ": brute " << d;
        EXPECT_EQ(r.distance, d) << "query " << q;
      } else {
        EXPECT_EQ(r.status, DistanceStatus::kBeyondMargin) << "query " << q << ": brute " << d;
      }
    }
    EXPECT_GT(within, 200);
  }
}

// A budget of a handful of node pairs cannot finish a near-contact query: the answer says so,
// and its distance is never more than the true distance.
TEST(DualTree, ABudgetThatRunsOutGivesALowerBound) {
  const double margin = 0.3;
  const PointCloud grabber = Grabber();
  const PointCloud& env = PaperEnvironment();
  const Truth truth(env);
  PointsSoA scratch;
  // 60 near-contact poses and their brute-force distances, shared by every budget below.
  std::vector<Eigen::Isometry3d> poses;
  std::vector<double> truths;
  {
    std::mt19937_64 rng(3);
    std::uniform_int_distribution<Eigen::Index> pick(0, env.points.cols() - 1);
    std::uniform_real_distribution<double> clearance(0.0, 0.35);
    for (int q = 0; q < 60; ++q) {
      Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
      X_WA.linear() = RandomRotation(&rng);
      X_WA.translation() = env.points.col(pick(rng)).cast<double>() + Eigen::Vector3d(0, 0, 0.3 + clearance(rng)) -
                           X_WA.linear() * grabber.points.col(q).cast<double>();
      poses.push_back(X_WA);
      truths.push_back(truth.Distance(X_WA, grabber.points, &scratch));
    }
  }
  for (const char* spec : {"backend: dualtree, max_node_pairs: 1", "backend: dualtree, max_node_pairs: 20",
                           "backend: dualtree, max_node_pairs: 300", "backend: dualtree, max_open_pairs: 2",
                           "backend: dualtree, max_node_pairs: 300, warm_start: false"}) {
    auto backend = Make(spec, margin);
    backend->AddObject({"grabber", grabber, nullptr, nullptr});
    backend->AddObject({"environment", env, nullptr, nullptr});
    backend->AddPair(0, 1);
    int exhausted = 0, exact = 0;
    for (std::size_t q = 0; q < poses.size(); ++q) {
      PairResult r;
      backend->ComputeDistance(0, poses[q], Eigen::Isometry3d::Identity(), margin, &r);
      const double d = truths[q];
      if (r.status == DistanceStatus::kBudgetExhausted) {
        ++exhausted;
        EXPECT_TRUE(std::isfinite(r.distance));
        EXPECT_GE(r.distance, 0.0);
        EXPECT_LE(r.distance, d) << spec << " query " << q;  // a lower bound, never larger
      } else if (d <= margin) {
        ++exact;
        ASSERT_TRUE(r.within_margin()) << spec;
        EXPECT_NEAR(r.distance, d, 1e-9) << spec;
      } else {
        EXPECT_EQ(r.status, DistanceStatus::kBeyondMargin) << spec;
      }
    }
    EXPECT_GT(exhausted, 10) << spec;
    RecordProperty(spec, exact);
  }
  EXPECT_STREQ(ToString(DistanceStatus::kBudgetExhausted), "budget_exhausted");
}

// A deadline (checked every 64 node pairs) also cuts a long search short with a lower bound.
TEST(DualTree, ADeadlineThatRunsOutGivesALowerBound) {
  const PointCloud grabber = Grabber();
  const PointCloud env = Denser(PaperEnvironment(), 10, 9);
  const Truth truth(env);
  PointsSoA scratch;
  // 1 ns: any search that gets to its 64th node pair is over time.
  auto backend = Make("backend: dualtree, deadline_us: 0.001, warm_start: false", 0.3);
  backend->AddObject({"grabber", grabber, nullptr, nullptr});
  backend->AddObject({"environment", env, nullptr, nullptr});
  backend->AddPair(0, 1);
  std::mt19937_64 rng(4);
  std::uniform_int_distribution<Eigen::Index> pick(0, env.points.cols() - 1);
  int exhausted = 0;
  for (int q = 0; q < 20; ++q) {
    Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
    X_WA.linear() = RandomRotation(&rng);
    X_WA.translation() = env.points.col(pick(rng)).cast<double>() + Eigen::Vector3d(0, 0, 0.35) -
                         X_WA.linear() * grabber.points.col(q).cast<double>();
    PairResult r;
    backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &r);
    if (r.status != DistanceStatus::kBudgetExhausted) continue;
    ++exhausted;
    EXPECT_LE(r.distance, truth.Distance(X_WA, grabber.points, &scratch));
  }
  EXPECT_GT(exhausted, 10);
}

TEST(DualTree, AnUpdatedObjectIsSearchedFromItsNewTree) {
  auto backend = Make("backend: dualtree", 0.3);
  auto brute = Make("backend: brute", 0.3);
  const PointCloud grabber = Grabber();
  const PointCloud& env = PaperEnvironment();
  for (DistanceBackend* b : {backend.get(), brute.get()}) {
    b->AddObject({"grabber", grabber, nullptr, nullptr});
    b->AddObject({"environment", env, nullptr, nullptr});
    b->AddPair(0, 1);
  }
  Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
  X_WA.translation() = env.points.col(100).cast<double>() + Eigen::Vector3d(0, 0, 0.5);
  PairResult r, t;
  backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &r);  // warm pair from the old cloud
  PointCloud moved = env;
  moved.points.row(2).array() += 0.1f;  // everything 10 cm up: now within the margin
  for (DistanceBackend* b : {backend.get(), brute.get()}) b->UpdateObject(1, {"environment", moved, nullptr, nullptr});
  backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &r);
  brute->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &t);
  ASSERT_EQ(r.status, t.status);
  if (t.within_margin()) EXPECT_NEAR(r.distance, t.distance, 1e-9);
  EXPECT_THROW(backend->UpdateObject(1, {"empty", PointCloud{}, nullptr, nullptr}), ArgumentError);
  backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &r);  // the old tree still there
  EXPECT_EQ(r.status, t.status);
}

TEST(DualTree, BadOptionsNameTheKey) {
  auto message = [](const std::string& yaml) {
    try {
      CreateBackend(ParseBackendConfig(yaml, "cfg.yaml"));
    } catch (const LoadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message("distance: {backend: dualtree, leaf_size: 9}"), AllOf(HasSubstr("cfg.yaml: distance.leaf_size"), HasSubstr("[1, 8]")));
  EXPECT_THAT(message("distance: {backend: dualtree, max_node_pairs: 0}"), HasSubstr("distance.max_node_pairs"));
  EXPECT_THAT(message("distance: {backend: dualtree, max_node_pairs: 1e30}"), HasSubstr("distance.max_node_pairs"));
  EXPECT_THAT(message("distance: {backend: dualtree, max_node_pairs: 2.5}"), HasSubstr("distance.max_node_pairs"));
  EXPECT_THAT(message("distance: {backend: dualtree, max_open_pairs: 1}"), HasSubstr("distance.max_open_pairs"));
  EXPECT_THAT(message("distance: {backend: dualtree, deadline_us: -1}"), HasSubstr("distance.deadline_us"));
  EXPECT_THAT(message("distance: {backend: dualtree, warm_start: maybe}"), HasSubstr("distance.warm_start"));
  EXPECT_THAT(message("distance: {backend: dualtree, budget: 3}"), AllOf(HasSubstr("distance.budget"), HasSubstr("unknown option")));
}

}  // namespace
}  // namespace craneguard

namespace craneguard {
namespace {

// A budget that cannot finish: the world reports it, and the closed loop treats it as "slow
// down" (the stop ramp, the budget_exhausted flag), never as a distance to act on.
TEST(DualTree, TheClosedLoopRampsDownWhenTheBudgetRunsOut) {
  Scenario scenario = Scenario::Load(test::SourcePath("scenarios/paper_fast.yaml"));
  ASSERT_EQ(scenario.distance.backend, "dualtree");
  scenario.distance.options["max_node_pairs"] = "1";
  for (auto& goal : scenario.goals) goal.time_limit = 0.3;
  const RunResult run = RunScenario(scenario, RunOptions{});
  ASSERT_GT(run.cycles, 0);
  EXPECT_EQ(run.stop_cycles, run.cycles);
  EXPECT_TRUE(run.stop_flags & protocol::kBudgetExhausted);
  EXPECT_FALSE(run.stop_flags & protocol::kBackendError);
}

}  // namespace
}  // namespace craneguard
