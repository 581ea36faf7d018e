// Every point backend against brute force on the same clouds: results within the margin must be
// exact (distance to 1e-6 m, closest pair up to ties), and no pair within the margin may be
// reported beyond it.

#include <fstream>
#include <random>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

PointCloud SampleBox(const Eigen::Vector3d& size, int n, uint64_t seed) {
  SamplerOptions o;
  o.num_points = n;
  o.seed = seed;
  return SampleSurface(MakeBoxMesh(size), o).cloud;
}

// A floor patch and a 1 × 1 × 1.5 m box on it, like the paper's scene, as one environment cloud.
PointCloud Environment() {
  PointCloud floor = SampleBox({6.0, 6.0, 0.02}, 3000, 11);
  PointCloud box = SampleBox({1.0, 1.0, 1.5}, 2500, 12);
  box.points.row(2).array() += 0.75f;
  box.points.row(0).array() += 2.5f;
  PointCloud env;
  env.points.resize(3, floor.points.cols() + box.points.cols());
  env.points << floor.points, box.points;
  return env;
}

Eigen::Isometry3d RandomPose(std::mt19937* rng, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector4d q(n(*rng), n(*rng), n(*rng), n(*rng));
  X.linear() = Eigen::Quaterniond(q.normalized()).toRotationMatrix();
  for (int i = 0; i < 3; ++i) X.translation()[i] = lo[i] + (hi[i] - lo[i]) * u(*rng);
  return X;
}

// `spec` is the inside of a distance map, e.g. "backend: fcl, mode: points".
std::unique_ptr<DistanceBackend> Make(const std::string& spec, double margin) {
  return CreateBackend(ParseBackendConfig("distance: {" + spec + ", margin: " + std::to_string(margin) + "}", "test"));
}

class PointBackendTest : public ::testing::TestWithParam<std::string> {};

TEST_P(PointBackendTest, EqualsBruteForceWithinTheMargin) {
  const double margin = 0.3;
  auto backend = Make(GetParam(), margin);
  auto brute = Make("backend: brute", margin);
  SamplerOptions o;
  const PointCloud grabber = SampleSurface(LoadMesh(test::SourcePath("models/hiab_xs033/meshes/grabber.stl")), o).cloud;
  const PointCloud env = Environment();
  for (DistanceBackend* b : {backend.get(), brute.get()}) {
    b->AddObject({"grabber", grabber, nullptr, nullptr});
    b->AddObject({"env", env, nullptr, nullptr});
    b->AddPair(0, 1);
  }
  std::mt19937 rng(7);
  int within = 0, beyond = 0;
  for (int trial = 0; trial < 400; ++trial) {
    // Around the obstacle, from inside it to well beyond the margin.
    const Eigen::Isometry3d X_WA = RandomPose(&rng, {1.2, -1.2, 0.2}, {3.8, 1.2, 2.8});
    const Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
    PairResult r, truth;
    backend->ComputeDistance(0, X_WA, X_WB, margin, &r);
    brute->ComputeDistance(0, X_WA, X_WB, margin, &truth);
    ASSERT_EQ(truth.status == DistanceStatus::kWithinMargin, truth.distance <= margin);
    if (truth.within_margin()) {
      ++within;
      ASSERT_EQ(r.status, DistanceStatus::kWithinMargin) << "false negative at trial " << trial << ", brute " << truth.distance;
      EXPECT_NEAR(r.distance, truth.distance, 1e-6) << trial;
      if (GetParam() == "backend: dualtree" || GetParam() == "backend: nanoflann_exact")
        EXPECT_NEAR(r.distance, truth.distance, 1e-9) << trial;  // both exact in double
      if (r.index_a != truth.index_a || r.index_b != truth.index_b) {
        // A tie: another pair at the same distance.
        EXPECT_NEAR((r.p_WCa - r.p_WCb).norm(), truth.distance, 1e-9);
      }
      EXPECT_NEAR((r.p_WCa - r.p_WCb).norm(), r.distance, 1e-9);
      EXPECT_NEAR(r.nhat_BA_W.norm(), 1.0, 1e-9);
      EXPECT_TRUE((X_WA * r.p_ACa).isApprox(r.p_WCa, 1e-9));
      EXPECT_TRUE((X_WB * r.p_BCb).isApprox(r.p_WCb, 1e-9));
      if (r.index_a >= 0) EXPECT_TRUE(r.p_ACa.cast<float>().isApprox(grabber.points.col(r.index_a), 1e-6f));
    } else {
      ++beyond;
      EXPECT_EQ(r.status, DistanceStatus::kBeyondMargin) << trial;
    }
  }
  EXPECT_GT(within, 50);  // the draw covers both sides of the margin
  EXPECT_GT(beyond, 50);
}

TEST_P(PointBackendTest, MatchesBruteForceOnSmallRandomClouds) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const double margin = 0.05 + 0.5 * (trial % 7) / 7.0;
    auto backend = Make(GetParam(), margin);
    auto brute = Make("backend: brute", margin);
    const PointCloud a = SampleBox({0.5, 0.2, 0.1}, 50 + trial, 100 + trial);
    const PointCloud b = SampleBox({0.3, 0.3, 0.3}, 80, 200 + trial);
    for (DistanceBackend* be : {backend.get(), brute.get()}) {
      be->AddObject({"a", a, nullptr, nullptr});
      be->AddObject({"b", b, nullptr, nullptr});
      be->AddPair(0, 1);
      be->AddPair(1, 0);
    }
    const Eigen::Isometry3d X_WA = RandomPose(&rng, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5});
    const Eigen::Isometry3d X_WB = RandomPose(&rng, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5});
    for (PairId p : {0, 1}) {
      PairResult r, truth;
      backend->ComputeDistance(p, p ? X_WB : X_WA, p ? X_WA : X_WB, margin, &r);
      brute->ComputeDistance(p, p ? X_WB : X_WA, p ? X_WA : X_WB, margin, &truth);
      ASSERT_EQ(r.status, truth.status) << trial;
      if (truth.within_margin()) EXPECT_NEAR(r.distance, truth.distance, 1e-6);
    }
  }
}

TEST_P(PointBackendTest, RejectsBadInputWithAStatusOrAnError) {
  auto backend = Make(GetParam(), 0.3);
  EXPECT_THROW(backend->AddObject({"empty", PointCloud{}, nullptr, nullptr}), ArgumentError);
  PointCloud nan_cloud;
  nan_cloud.points = Eigen::Matrix3Xf::Constant(3, 2, std::nanf(""));
  EXPECT_THROW(backend->AddObject({"nan", nan_cloud, nullptr, nullptr}), ArgumentError);
  backend->AddObject({"a", SampleBox({1, 1, 1}, 10, 1), nullptr, nullptr});
  EXPECT_THROW(backend->AddPair(0, 5), ArgumentError);
  backend->AddPair(0, 0);
  PairResult r;
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = std::nan("");
  backend->ComputeDistance(0, bad, Eigen::Isometry3d::Identity(), 0.3, &r);
  EXPECT_EQ(r.status, DistanceStatus::kInvalidInput);
  Eigen::Isometry3d sheared = Eigen::Isometry3d::Identity();
  sheared.linear()(0, 1) = 0.5;
  backend->ComputeDistance(0, sheared, Eigen::Isometry3d::Identity(), 0.3, &r);
  EXPECT_EQ(r.status, DistanceStatus::kInvalidInput);
  for (double margin : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    backend->ComputeDistance(0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), margin, &r);
    EXPECT_EQ(r.status, DistanceStatus::kInvalidInput) << margin;
  }
  backend->ComputeDistance(3, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), 0.3, &r);
  EXPECT_EQ(r.status, DistanceStatus::kInvalidInput);
}

// The one update rule (PairwiseBackend): a replaced object is used by every pair that names it,
// on either side, with a workspace for its new size (here it grows 8× and becomes the larger
// side of its pairs, which switches the side a tree backend searches from); an unusable
// replacement throws and leaves every answer as it was, bit for bit.
TEST_P(PointBackendTest, ReplacedObjectsAreUsedByEveryPairAndUnusableOnesChangeNothing) {
  const double margin = 0.4;
  auto backend = Make(GetParam(), margin);
  auto brute = Make("backend: brute", margin);
  for (DistanceBackend* be : {backend.get(), brute.get()}) {
    be->AddObject({"a", SampleBox({0.4, 0.3, 0.2}, 300, 1), nullptr, nullptr});
    be->AddObject({"b", SampleBox({0.3, 0.3, 0.3}, 100, 2), nullptr, nullptr});
    be->AddObject({"c", SampleBox({0.2, 0.5, 0.2}, 200, 3), nullptr, nullptr});
    for (auto [a, b] : {std::pair{0, 1}, {1, 0}, {2, 1}, {0, 2}}) be->AddPair(a, b);
  }
  std::mt19937 rng(5);
  std::vector<Eigen::Isometry3d> X_WO(3);
  const auto answers = [&](DistanceBackend* be) {
    std::vector<PairResult> out(4);
    const int pairs[4][2] = {{0, 1}, {1, 0}, {2, 1}, {0, 2}};
    for (int p = 0; p < 4; ++p) be->ComputeDistance(p, X_WO[pairs[p][0]], X_WO[pairs[p][1]], margin, &out[p]);
    return out;
  };
  const auto expect_as_brute = [&](const std::string& when) {
    const std::vector<PairResult> r = answers(backend.get()), truth = answers(brute.get());
    for (int p = 0; p < 4; ++p) {
      ASSERT_EQ(r[p].status, truth[p].status) << when << ", pair " << p;
      if (truth[p].within_margin()) EXPECT_NEAR(r[p].distance, truth[p].distance, 1e-6) << when << ", pair " << p;
    }
  };
  int within = 0;
  for (int trial = 0; trial < 20; ++trial) {
    for (auto& X : X_WO) X = RandomPose(&rng, {-0.6, -0.6, -0.6}, {0.6, 0.6, 0.6});
    if (trial == 5) {
      const PointCloud grown = SampleBox({0.5, 0.4, 0.3}, 800, 4);
      for (DistanceBackend* be : {backend.get(), brute.get()}) be->UpdateObject(1, {"b", grown, nullptr, nullptr});
    }
    if (trial == 10) {
      const std::vector<PairResult> before = answers(backend.get());
      EXPECT_THROW(backend->UpdateObject(1, {"b", PointCloud{}, nullptr, nullptr}), ArgumentError);
      EXPECT_THROW(backend->UpdateObject(3, {"d", SampleBox({1, 1, 1}, 10, 5), nullptr, nullptr}), ArgumentError);
      const std::vector<PairResult> after = answers(backend.get());
      for (int p = 0; p < 4; ++p) {
        EXPECT_EQ(after[p].status, before[p].status) << p;
        EXPECT_EQ(after[p].distance, before[p].distance) << p;
        EXPECT_EQ(after[p].index_a, before[p].index_a) << p;
        EXPECT_EQ(after[p].index_b, before[p].index_b) << p;
      }
    }
    expect_as_brute("trial " + std::to_string(trial));
    for (const PairResult& r : answers(brute.get())) within += r.within_margin();
  }
  EXPECT_GT(within, 20);  // the poses put pairs on both sides of the margin
  EXPECT_LT(within, 80);
}

INSTANTIATE_TEST_SUITE_P(Backends, PointBackendTest,
                         ::testing::Values("backend: eobb", "backend: brute", "backend: fcl, mode: points", "backend: dualtree",
                                           "backend: nanoflann_exact"),
                         [](const auto& info) {
                           std::string n = info.param.substr(9);
                           return n.find("fcl") == 0 ? std::string("fcl_points") : n;
                         });

TEST(Eobb, SeparatedBoxesExamineNoPoints) {
  auto eobb = Make("backend: eobb", 0.3);
  eobb->AddObject({"a", SampleBox({1, 1, 1}, 100, 1), nullptr, nullptr});
  eobb->AddObject({"b", SampleBox({1, 1, 1}, 100, 2), nullptr, nullptr});
  eobb->AddPair(0, 1);
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translation().x() = 1.0 + 2 * 0.3 + 0.01;  // EOBBs 1 cm apart
  PairResult r;
  eobb->ComputeDistance(0, Eigen::Isometry3d::Identity(), X_WB, 0.3, &r);
  EXPECT_EQ(r.status, DistanceStatus::kBeyondMargin);
  EXPECT_EQ(r.examined_a + r.examined_b, 0);
  X_WB.translation().x() = 1.2;  // 0.2 m gap: within the margin, only the facing sides examined
  eobb->ComputeDistance(0, Eigen::Isometry3d::Identity(), X_WB, 0.3, &r);
  EXPECT_EQ(r.status, DistanceStatus::kWithinMargin);
  EXPECT_NEAR(r.distance, 0.2, 0.05);
  EXPECT_LT(r.examined_a, 100);
  EXPECT_LT(r.examined_b, 100);
}

TEST(BackendConfig, BadValuesNameTheKey) {
  auto message = [](const std::string& yaml) {
    try {
      CreateBackend(ParseBackendConfig(yaml, "cfg.yaml"));
    } catch (const LoadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message("distance: {backend: nosuch}"),
              AllOf(HasSubstr("cfg.yaml: distance.backend"), HasSubstr("nosuch"), HasSubstr("eobb"), HasSubstr("brute")));
  EXPECT_THAT(message("distance: {backend: eobb, margin: 0}"), HasSubstr("distance.margin"));
  EXPECT_THAT(message("distance: {backend: eobb, margin: -0.1}"), HasSubstr("distance.margin"));
  EXPECT_THAT(message("distance: {backend: eobb, margin: .nan}"), HasSubstr("distance.margin"));
  EXPECT_THAT(message("distance: {backend: eobb, margin: nan}"), HasSubstr("distance.margin"));
  EXPECT_THAT(message("distance: {backend: eobb, margin: 0.3, delta_x: 0.2}"), AllOf(HasSubstr("distance.delta_x"), HasSubstr("margin")));
  EXPECT_THAT(message("distance: {backend: eobb, delta: 0.2}"), AllOf(HasSubstr("distance.delta"), HasSubstr("unknown option")));
  EXPECT_THAT(message("distance: {backend: eobb, leaf_size: many}"), HasSubstr("distance.leaf_size"));
  EXPECT_THAT(message("distance: [1, 2"), HasSubstr("cfg.yaml:"));
}

TEST(BackendConfig, SwappingTheBackendKeyInAFileSwapsTheBackend) {
  const std::string dir = test::TempDir("config_swap");
  for (const char* name : {"eobb", "brute"}) {
    std::ofstream(dir + "/c.yaml") << "distance:\n  backend: " << name << "\n  margin: 0.25\n";
    const BackendConfig config = LoadBackendConfig(dir + "/c.yaml");
    EXPECT_EQ(config.margin, 0.25);
    EXPECT_EQ(CreateBackend(config)->name(), name);
  }
}

}  // namespace
}  // namespace craneguard
