// The mapped volume's boundary as an obstacle: the nearest approach equals the box's own signed
// distance field, the world answers with the wall when it is nearer than every scanned point,
// and in closed loop the crane stops inside the box while without the wall it drives through.

#include "craneguard/world/mapped_volume.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/control/apf_controller.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/crane_sim.h"
#include "craneguard/world/collision_world.h"
#include "test_paths.h"

namespace craneguard {
namespace {

// The textbook box SDF (Quílez): > 0 outside. The boundary distance is its negation.
double BoxSdf(const Eigen::Vector3d& p, const Aabb& box) {
  const Eigen::Vector3d q = (p - box.center()).cwiseAbs() - box.half_size();
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

TEST(MappedVolume, NearestApproachIsTheBoxSignedDistance) {
  const Aabb box{Eigen::Vector3d(-1.0, -2.0, 0.0), Eigen::Vector3d(3.0, 1.5, 2.5)};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 4.5);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix3Xf p_AL(3, 40);
    for (Eigen::Index i = 0; i < p_AL.cols(); ++i) p_AL.col(i) = Eigen::Vector3f(u(rng), u(rng), u(rng)) * 0.3f;
    Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
    X_WA.linear() = Eigen::AngleAxisd(u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    X_WA.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
    double expected = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < p_AL.cols(); ++i) expected = std::min(expected, -BoxSdf(X_WA * p_AL.col(i).cast<double>(), box));
    BoundaryApproach b;
    // A sphere that holds every point (|p| ≤ 0.3·4.5·√3): the early out must never hide the answer.
    ASSERT_TRUE(NearestBoundaryApproach(p_AL, X_WA, Eigen::Vector3d::Zero(), 2.4, box, 1e9, &b)) << trial;
    EXPECT_NEAR(b.signed_distance, expected, 1e-9) << trial;
    // The boundary point is on a face, at the signed distance from the link point, and nhat
    // points from it into the box.
    EXPECT_NEAR(BoxSdf(b.p_WCb, box), 0.0, 1e-9) << trial;
    EXPECT_NEAR((b.p_WCa - b.p_WCb).norm(), std::abs(b.signed_distance), 1e-9) << trial;
    EXPECT_NEAR(b.nhat_W.norm(), 1.0, 1e-12) << trial;
    EXPECT_LT(BoxSdf(b.p_WCb + 1e-3 * b.nhat_W, box), 0.0) << trial;
  }
}

TEST(MappedVolume, FarLinksAndUnboundedFacesAreNeverNear) {
  const Eigen::Matrix3Xf p_AL = Eigen::Matrix3Xf::Zero(3, 1);
  const Aabb box{Eigen::Vector3d::Constant(-1.0), Eigen::Vector3d::Constant(1.0)};
  BoundaryApproach b;
  b.index = 42;
  EXPECT_FALSE(NearestBoundaryApproach(p_AL, Eigen::Isometry3d::Identity(), Eigen::Vector3d::Zero(), 0.0, box, 0.5, &b));
  EXPECT_EQ(b.index, 42) << "a miss leaves the output alone";
  EXPECT_TRUE(NearestBoundaryApproach(p_AL, Eigen::Isometry3d::Identity(), Eigen::Vector3d::Zero(), 0.0, box, 1.5, &b));
  EXPECT_DOUBLE_EQ(b.signed_distance, 1.0);
  const double inf = std::numeric_limits<double>::infinity();
  const Aabb open{Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf)};
  EXPECT_FALSE(NearestBoundaryApproach(p_AL, Eigen::Isometry3d::Identity(), Eigen::Vector3d::Zero(), 0.0, open, 1e300, &b));
  EXPECT_FALSE(NearestBoundaryApproach(Eigen::Matrix3Xf(3, 0), Eigen::Isometry3d::Identity(), Eigen::Vector3d::Zero(), 0.0, box, 1e9, &b));
}

Eigen::VectorXd Start(const RobotModel& crane) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  q << 0.0, 0.5, -1.2, 0.3, 0, 0;
  SetPlumbPassiveAngles(crane, &q);
  return q;
}

// A few floor points far below: the only scanned geometry.
PointCloud FarFloor() {
  PointCloud floor;
  floor.points.resize(3, 4);
  floor.points << -5, 5, -5, 5, -5, -5, 5, 5, -3, -3, -3, -3;
  return floor;
}

CollisionRules Rules() {
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 300;
  return rules;
}

// The farthest any watched link's points reach along +x, m.
double ReachX(const CollisionWorld& world) {
  double x = -std::numeric_limits<double>::infinity();
  for (const WatchedPair& p : world.pairs()) {
    const Eigen::Matrix3Xf& c = world.link_cloud(p.link_a)->surface.cloud.points;
    const Eigen::Isometry3d& X_WL = world.kinematics().X_WL[static_cast<std::size_t>(p.link_a)];
    for (Eigen::Index i = 0; i < c.cols(); ++i) x = std::max(x, (X_WL * c.col(i).cast<double>()).x());
  }
  return x;
}

TEST(MappedVolume, TheWorldAnswersWithTheWallWhenItIsNearest) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q = Start(crane);
  CollisionWorld world(crane, Rules(), ObjectGeometry{"floor", FarFloor(), nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  ASSERT_EQ(world.Update(q), WorldStatus::kOk);
  const double reach = ReachX(world);
  for (const PairResult& r : world.results()) EXPECT_FALSE(r.within_margin()) << "nothing scanned is near";
  world.SetMappedVolume({Eigen::Vector3d(-10, -10, -10), Eigen::Vector3d(reach + 0.2, 10, 10)});
  ASSERT_EQ(world.Update(q), WorldStatus::kOk);
  int walls = 0;
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < world.pairs().size(); ++i) {
    const PairResult& r = world.results()[i];
    if (!(r.clearance_terms & kTermMappedBoundary)) continue;
    ++walls;
    ASSERT_TRUE(r.within_margin());
    EXPECT_NEAR(r.nhat_BA_W.x(), -1.0, 1e-12) << "away from the +x face";
    EXPECT_NEAR(r.p_WCb.x(), reach + 0.2, 1e-12);
    const double covering = world.link_cloud(world.pairs()[i].link_a)->surface.covering_radius_m;
    EXPECT_NEAR(r.clearance_lower_bound_m, r.distance - covering, 1e-12);
    nearest = std::min(nearest, r.distance);
  }
  EXPECT_GT(walls, 0);
  EXPECT_NEAR(nearest, 0.2, 1e-6);
  // A link outside the volume: distance 0, and a negative certified clearance by how far out.
  world.SetMappedVolume({Eigen::Vector3d(-10, -10, -10), Eigen::Vector3d(reach - 0.1, 10, 10)});
  ASSERT_EQ(world.Update(q), WorldStatus::kOk);
  EXPECT_LT(world.MinClearanceLowerBound(), -0.1 + 1e-6);
  EXPECT_DOUBLE_EQ(world.MinDistance(), 0.0);
}

// The wall is one more obstacle: it can lower a pair's certified bound, never raise it, also
// where the environment's own bound (here 0.05 m) makes the scanned points' bound the lower one.
TEST(MappedVolume, TheWallNeverRaisesACertifiedBound) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q = Start(crane);
  CollisionWorld world(crane, Rules(), ObjectGeometry{"floor", FarFloor(), nullptr, nullptr, {0.05, kTermEnvSpacing}},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  ASSERT_EQ(world.Update(q), WorldStatus::kOk);
  const std::vector<PairResult> without = world.results();
  const double reach = ReachX(world);
  for (double gap : {0.29, 0.27, 0.2, 0.05, -0.1}) {
    world.SetMappedVolume({Eigen::Vector3d(-10, -10, -10), Eigen::Vector3d(reach + gap, 10, 10)});
    ASSERT_EQ(world.Update(q), WorldStatus::kOk);
    bool wall = false;
    for (std::size_t i = 0; i < without.size(); ++i) {
      const PairResult& r = world.results()[i];
      EXPECT_LE(r.clearance_lower_bound_m, without[i].clearance_lower_bound_m) << gap << " " << world.pairs()[i].name;
      wall = wall || (r.clearance_terms & kTermMappedBoundary);
    }
    // Beyond margin − 0.05 the scanned side's bound (margin − covering − 0.05) is the lower.
    EXPECT_EQ(wall, gap < 0.25) << gap;
  }
  EXPECT_THROW(world.SetMappedVolume({Eigen::Vector3d::Constant(-1), Eigen::Vector3d(1, std::nan(""), 1)}), ArgumentError);
}

// The goal lies 1.5 m beyond the volume's +x face, hydraulics slow and delayed: with the wall the
// crane stops inside the volume, without it the same controller drives the links out of it.
TEST(MappedVolume, ClosedLoopTheCraneStaysInsideTheMappedVolume) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  ActuatorParams a;
  a.time_constant = 0.35;
  a.command_delay = 0.03;
  a.max_acceleration_factor = 1.0;
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.35;
  params.k_v = 0.6;
  for (bool wall : {true, false}) {
    CollisionWorld world(crane, Rules(), ObjectGeometry{"floor", FarFloor(), nullptr, nullptr},
                         CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
    ASSERT_EQ(world.Update(q0), WorldStatus::kOk);
    const double face_x = ReachX(world) + 0.5;
    KinematicsData kin(crane);
    ComputeForwardKinematics(crane, q0, &kin);
    const Eigen::Vector3d goal = TcpPosition(crane, kin) + Eigen::Vector3d(0.5 + 1.5, 0, 0);
    if (wall) world.SetMappedVolume({Eigen::Vector3d(-10, -10, -10), Eigen::Vector3d(face_x, 10, 10)});
    ApfController controller(crane, params, a);
    CraneSim sim(crane, q0, a);
    Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
    double reach = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < 1500; ++k) {
      ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
      reach = std::max(reach, ReachX(world));
      ApfStepInfo info;
      controller.Step(world, sim.q(), goal, true, u, &info);
      sim.Advance(u, params.control_period);
    }
    if (wall) {
      EXPECT_LT(reach, face_x - params.d_safe + 0.01) << "a link came within d_safe of the unmapped side";
      EXPECT_GT(reach, face_x - 0.3) << "the crane must have come near the face";
    } else {
      EXPECT_GT(reach, face_x + 0.2) << "without the wall the goal takes the links out of the volume";
    }
  }
}

}  // namespace
}  // namespace craneguard
