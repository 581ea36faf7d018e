// The certified clearance lower bound the world puts in every result: d − r_link − r_env for
// link–environment pairs, d − r_a − r_b for self pairs, never above the true mesh clearance.

#include <random>

#include <gtest/gtest.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/world/collision_world.h"
#include "test_paths.h"

namespace craneguard {
namespace {

std::unique_ptr<DistanceBackend> Backend(const std::string& name, double margin) {
  return CreateBackend(ParseBackendConfig("distance: {backend: " + name + ", margin: " + std::to_string(margin) + "}", "t"));
}

// A box obstacle given to the world as its surface sampled at 3 cm (a stand-in environment whose
// bound the test states: every surface point within `spacing` of a sample).
struct Scene {
  TriangleMesh box_W;
  PointCloud cloud_W;
  double spacing = 0;
};

Scene BoxScene(const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
  Scene s;
  s.box_W = MakeBoxMesh(size);
  for (Eigen::Index i = 0; i < s.box_W.vertices.cols(); ++i) s.box_W.vertices.col(i) += centre;
  SamplerOptions o;
  o.num_points = 4000;
  const SampledSurface sampled = SampleSurface(s.box_W, o);
  s.cloud_W = sampled.cloud;
  s.spacing = sampled.covering_radius_m;
  return s;
}

TEST(ClearanceBound, EveryResultIsDistanceMinusItsPairsTerms) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Scene scene = BoxScene({3.0, 0.0, 0.6}, {0.8, 0.8, 1.2});
  CollisionRules rules;
  rules.points_per_link = 500;
  const ClearanceBound env_bound{scene.spacing, kTermEnvSpacing};
  CollisionWorld world(crane, rules, {"box", scene.cloud_W, nullptr, nullptr, env_bound}, Backend("brute", 0.5));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  q << 0.0, 0.3, -1.0, 0.4, 0, 0;
  ASSERT_EQ(world.Update(q), WorldStatus::kOk);
  int within = 0, self = 0;
  for (std::size_t i = 0; i < world.pairs().size(); ++i) {
    const WatchedPair& p = world.pairs()[i];
    const PairResult& r = world.results()[i];
    const double r_a = world.link_cloud(p.link_a)->surface.covering_radius_m;
    const double r_b = p.link_b < 0 ? scene.spacing : world.link_cloud(p.link_b)->surface.covering_radius_m;
    EXPECT_NEAR(p.bound.radius_m, r_a + r_b, 1e-15) << p.name;
    EXPECT_EQ(r.clearance_terms, p.link_b < 0 ? (kTermCoveringA | kTermEnvSpacing) : (kTermCoveringA | kTermCoveringB)) << p.name;
    if (r.within_margin()) {
      ++within;
      EXPECT_DOUBLE_EQ(r.clearance_lower_bound_m, r.distance - r_a - r_b) << p.name;
    } else {
      ASSERT_EQ(r.status, DistanceStatus::kBeyondMargin) << p.name;
      EXPECT_DOUBLE_EQ(r.clearance_lower_bound_m, p.margin - r_a - r_b) << p.name;
    }
    self += p.link_b >= 0;
  }
  EXPECT_GT(within, 0);
  EXPECT_GT(self, 0);
  EXPECT_DOUBLE_EQ(world.MinClearanceLowerBound(), MinClearanceLowerBound(world.results()));

  // A bad joint vector leaves no bound: NaN, which a safety check must treat as unsafe.
  q[0] = std::nan("");
  world.Update(q);
  EXPECT_TRUE(std::isnan(world.results()[0].clearance_lower_bound_m));
  EXPECT_TRUE(std::isnan(world.MinClearanceLowerBound()));
}

// Every point backend's world results carry the bound the same way (the world applies it, so a
// backend added later, such as dualtree, gets it too): the same bounds and terms as brute force.
TEST(ClearanceBound, EveryPointBackendCarriesTheSameBound) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Scene scene = BoxScene({3.0, 0.0, 0.6}, {0.8, 0.8, 1.2});
  CollisionRules rules;
  rules.points_per_link = 500;
  const ObjectGeometry box{"box", scene.cloud_W, nullptr, nullptr, {scene.spacing, kTermEnvSpacing}};
  CollisionWorld reference(crane, rules, box, Backend("brute", 0.5));
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> slew(-0.5, 0.5), lift(0.0, 0.9), fold(-1.8, -0.4), tele(0.0, 1.2);
  std::vector<Eigen::VectorXd> poses;
  for (int k = 0; k < 12; ++k) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
    q << slew(rng), lift(rng), fold(rng), tele(rng), 0, 0;
    SetPlumbPassiveAngles(crane, &q);
    poses.push_back(q);
  }
  for (const std::string name : {"eobb", "dualtree"}) {
    CollisionWorld world(crane, rules, box, Backend(name, 0.5));
    int within = 0;
    for (const Eigen::VectorXd& q : poses) {
      ASSERT_EQ(reference.Update(q), WorldStatus::kOk);
      ASSERT_EQ(world.Update(q), WorldStatus::kOk) << name;
      for (std::size_t i = 0; i < world.pairs().size(); ++i) {
        const PairResult &r = world.results()[i], &b = reference.results()[i];
        ASSERT_EQ(r.status, b.status) << name << " " << world.pairs()[i].name;
        EXPECT_EQ(r.clearance_terms, b.clearance_terms) << name << " " << world.pairs()[i].name;
        EXPECT_NEAR(r.clearance_lower_bound_m, b.clearance_lower_bound_m, 1e-9) << name << " " << world.pairs()[i].name;
        EXPECT_LT(r.clearance_lower_bound_m, r.within_margin() ? r.distance : world.pairs()[i].margin) << name;
        within += r.within_margin();
      }
    }
    EXPECT_GT(within, 5) << name;
  }
}

// Over random crane poses, the bound never exceeds the true clearance between the link meshes
// and the box (FCL on the meshes, as the judge measures it).
TEST(ClearanceBound, NeverExceedsTheTrueMeshClearance) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Scene scene = BoxScene({3.0, 0.0, 0.6}, {0.8, 0.8, 1.2});
  CollisionRules rules;
  rules.points_per_link = 1000;
  rules.self_collision = false;
  CollisionWorld world(crane, rules, {"box", scene.cloud_W, nullptr, nullptr, {scene.spacing, kTermEnvSpacing}},
                       Backend("brute", 0.5));
  auto judge = Backend("fcl", 10.0);  // m: the largest margin a config may state; every link is nearer
  const ObjectId box = judge->AddObject({"box", {}, std::make_shared<TriangleMesh>(scene.box_W), nullptr, {}});
  std::vector<PairId> judged;
  for (const auto& p : world.pairs())
    judged.push_back(judge->AddPair(judge->AddObject({p.name, {}, std::make_shared<TriangleMesh>(crane.link(p.link_a).collision_mesh), nullptr, {}}), box));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> slew(-0.5, 0.5), lift(0.0, 0.9), fold(-1.8, -0.4), tele(0.0, 1.2);
  int near = 0;
  for (int k = 0; k < 60; ++k) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
    q << slew(rng), lift(rng), fold(rng), tele(rng), 0, 0;
    SetPlumbPassiveAngles(crane, &q);
    ASSERT_EQ(world.Update(q), WorldStatus::kOk);
    for (std::size_t i = 0; i < world.pairs().size(); ++i) {
      PairResult truth;
      judge->ComputeDistance(judged[i], world.kinematics().X_WL[static_cast<std::size_t>(world.pairs()[i].link_a)],
                             Eigen::Isometry3d::Identity(), 10.0, &truth);
      ASSERT_TRUE(truth.within_margin());
      const PairResult& r = world.results()[i];
      EXPECT_LE(r.clearance_lower_bound_m, std::max(0.0, truth.distance) + 1e-9) << world.pairs()[i].name << " pose " << k;
      near += r.within_margin();
    }
  }
  EXPECT_GT(near, 10);  // the check saw pairs near the box, not only far ones
}

}  // namespace
}  // namespace craneguard
