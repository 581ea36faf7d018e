// The safety filter: its stop prediction is the simulator's motion, and in closed loop with
// slow, delayed hydraulics it keeps every point out of d_safe.

#include "craneguard/control/safety_filter.h"

#include <gtest/gtest.h>

#include "craneguard/control/apf_controller.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/crane_sim.h"
#include "craneguard/sim/judge.h"
#include "test_paths.h"

namespace craneguard {
namespace {

Eigen::VectorXd Start(const RobotModel& crane) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  q << 0.0, 0.5, -1.2, 0.3, 0, 0;
  SetPlumbPassiveAngles(crane, &q);
  return q;
}

ActuatorParams Sluggish(bool compensated) {
  ActuatorParams a;
  a.time_constant = 0.35;
  a.deadband = 0.12;
  a.deadband_compensation = compensated;
  a.max_acceleration_factor = 1.0;
  a.command_delay = 0.03;  // three control periods in flight
  a.pendulum_damping = 0.15;
  return a;
}

// What the filter predicts for "send c now, then ramp to zero" is what the simulated crane does.
TEST(SafetyFilter, StopPredictionIsTheSimulatorsMotion) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  for (bool compensated : {true, false}) {
    const ActuatorParams a = Sluggish(compensated);
    SafetyFilterParams p;
    SafetyFilter filter(crane, a, p);
    CraneSim sim(crane, Start(crane), a);
    Eigen::VectorXd u(4);
    u << 0.15, -0.1, 0.2, 0.25;  // fast enough to saturate the acceleration limit
    for (int k = 0; k < 40; ++k) {
      filter.Commit(u);
      sim.Advance(u, p.control_period);
    }
    FilterVector c(4);
    c << 0.2, -0.15, 0.25, 0.3;
    const double ramp = 0.2;
    std::array<FilterVector, SafetyFilter::kMaxCheckpoints> stop;
    const int n = filter.PredictStop(c, ramp, &stop);
    ASSERT_GT(n, 2);
    Eigen::VectorXd q_before = sim.q().head(4);
    sim.Advance(c, p.control_period);
    for (int i = 1; i < 400; ++i) {
      const double scale = std::max(0.0, 1.0 - i * p.control_period / ramp);
      sim.Advance(Eigen::VectorXd(c * scale), p.control_period);
    }
    const Eigen::VectorXd moved = sim.q().head(4) - q_before;
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(stop[static_cast<std::size_t>(n - 1)][j], moved[j], 2e-3 + 0.01 * std::abs(moved[j])) << "joint " << j << (compensated ? " compensated" : " uncompensated");
  }
}

// A wall of points in the TCP's way, the goal behind it, hydraulics slow and delayed: the crane
// stops short of d_safe.
TEST(SafetyFilter, ClosedLoopStopsBeforeDSafeWithSlowDelayedHydraulics) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q0, &kin);
  const Eigen::Vector3d p_WG = TcpPosition(crane, kin);
  // A 1.6 m × 2 m wall across x, 0.7 m ahead of the TCP, from the floor up past the TCP.
  PointCloud wall;
  std::vector<float> xyz;
  for (double y = -0.8; y <= 0.8; y += 0.03)
    for (double z = 0.0; z <= p_WG.z() + 0.5; z += 0.03) xyz.insert(xyz.end(), {float(p_WG.x() + 0.7), float(p_WG.y() + y), float(z)});
  wall.points = Eigen::Map<Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 300;
  CollisionWorld world(crane, rules, ObjectGeometry{"wall", wall, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.35;
  params.k_v = 0.6;
  const ActuatorParams a = Sluggish(true);
  ApfController controller(crane, params, a);
  CraneSim sim(crane, q0, a);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  double closest = std::numeric_limits<double>::infinity();
  int changed = 0;
  for (int k = 0; k < 800; ++k) {
    ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
    closest = std::min(closest, world.MinDistance());
    ApfStepInfo info;
    controller.Step(world, sim.q(), p_WG + Eigen::Vector3d(1.5, 0, 0), true, u, &info);
    changed += info.filter.changed;
    sim.Advance(u, params.control_period);
  }
  EXPECT_GT(changed, 0) << "the wall must make the filter act";
  // The clouds' own sampling error is d_safe's business; the filter keeps d_safe in their terms
  // up to its first-order geometry (a few mm).
  EXPECT_GT(closest, params.d_safe - 0.01);
  EXPECT_LT(closest, 0.3) << "the crane must have come near the wall";
}

// A goal the crane reaches for with its telescope at full retraction speed, the hydraulics slow
// and delayed: the filter brakes the telescope (and every joint) to its end stop within the
// hydraulics' deceleration, so no joint arrives at a limit faster than the cushioning takes. The
// same command unfiltered drives the telescope into its stop (the measurement sees impacts).
TEST(SafetyFilter, JointsBrakeToTheirEndStopsInsteadOfHittingThem) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q0, &kin);
  const Eigen::Vector3d p_WG = TcpPosition(crane, kin);
  PointCloud far;  // nothing near the crane
  far.points = Eigen::Vector3f(30, 30, 30);
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 300;
  CollisionWorld world(crane, rules, ObjectGeometry{"far", far, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.6;
  params.k_v = 1.5;
  const ActuatorParams a = Sluggish(true);
  // In towards the column and down: the telescope retracts to its stop on the way.
  const Eigen::Vector3d goal = p_WG + Eigen::Vector3d(-1.6, 0, -0.3);
  ApfController controller(crane, params, a);
  CraneSim sim(crane, q0, a);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  int at_limit = 0, limits_watched = 0;
  const int telescope = crane.joint(crane.FindJoint("telescope")).q_index;
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
    ApfStepInfo info;
    controller.Step(world, sim.q(), goal, true, u, &info);
    limits_watched += info.filter.joint_limits > 0;
    sim.Advance(u, params.control_period);
    at_limit += sim.q()[telescope] < 1e-3;
  }
  EXPECT_GT(limits_watched, 0) << "the telescope's stop must come within reach of its braking";
  EXPECT_GT(at_limit, 0) << "the telescope must have been driven to its limit";
  EXPECT_EQ(sim.end_stop_impacts().count, 0) << "the worst at " << 100 * sim.end_stop_impacts().worst_fraction << " % of top speed";

  // The measurement itself: full retraction, unfiltered, hits the stop at full speed.
  CraneSim raw(crane, q0, a);
  Eigen::VectorXd in = Eigen::VectorXd::Zero(4);
  in[3] = -crane.joint(crane.FindJoint("telescope")).max_velocity;
  for (int k = 0; k < 300; ++k) raw.Advance(in, params.control_period);
  EXPECT_GE(raw.end_stop_impacts().count, 1);
  EXPECT_GT(raw.end_stop_impacts().worst_fraction, 0.5);
}

// The grabber swings over the ground while the TCP is driven down into it. Its claw tips stand
// 0.31 m beside the swing hinge's plumb line, so as it tilts they drop towards the ground: a
// swing allowance of horizontal motion alone reads nothing there (the ground's normal is
// vertical). Every link's true clearance from the ground, judged at every 1 ms step against the
// true meshes, stays at or above d_safe, whichever way the swing was set going.
TEST(SafetyFilter, ASwingingGrabbersDropAsItTiltsIsAllowedFor) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q0, &kin);
  const Eigen::Vector3d p_WG = TcpPosition(crane, kin);
  const int grabber = crane.FindLink("grabber");
  const TriangleMesh& g = crane.link(grabber).collision_mesh;
  double lowest = std::numeric_limits<double>::infinity();
  for (Eigen::Index v = 0; v < g.vertices.cols(); ++v)
    lowest = std::min(lowest, (kin.X_WL[static_cast<std::size_t>(grabber)] * Eigen::Vector3d(g.vertices.col(v))).z());
  // The ground 0.16 m below the hanging claws: a slab in the judge's scene, its top face sampled
  // every 2 cm for the distance backend.
  const double ground = lowest - 0.16;
  Scene scene;
  SceneObject slab;
  slab.name = "ground";
  slab.type = "box";
  slab.mesh_W = MakeBoxMesh({5.0, 5.0, 0.2});
  slab.mesh_W.vertices.colwise() += Eigen::Vector3d(p_WG.x(), p_WG.y(), ground - 0.1);
  scene.objects.push_back(slab);
  std::vector<float> xyz;
  for (double x = -1.6; x <= 1.6; x += 0.02)
    for (double y = -1.6; y <= 1.6; y += 0.02) xyz.insert(xyz.end(), {float(p_WG.x() + x), float(p_WG.y() + y), float(ground)});
  PointCloud top;
  top.points = Eigen::Map<Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 6000;  // a covering radius well under the swing's drop
  rules.allowed = {{"rotator", "extension"}};  // the rotator hangs 5 cm under the extension's lug by design
  CollisionWorld world(crane, rules, ObjectGeometry{"ground", top, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: dualtree, margin: 0.3}", "t")));
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.35;
  params.k_v = 0.6;
  params.mu = 1e-6;  // next to no repulsion: the filter alone holds the crane off the ground
  ActuatorParams a = Sluggish(true);
  a.pendulum_damping = 0.02;
  // The swing set going by a jerk of one joint at full speed, stopped dead: slew either way
  // (a roll swing across the boom), the jib folding out (pitch, along it).
  for (const auto& [name, sign] : std::vector<std::pair<std::string, double>>{{"slew", 1}, {"slew", -1}, {"fold", 1}}) {
    const Joint& joint = crane.joint(crane.FindJoint(name));
    ApfController controller(crane, params, a);
    CraneSim sim(crane, q0, a);
    Judge judge(crane, scene, rules, 0.4);
    judge.MeasureBelow(params.d_safe);
    judge.Evaluate(sim.q(), sim.time());
    Eigen::VectorXd jerk = Eigen::VectorXd::Zero(4);
    jerk[joint.actuated_index] = sign * joint.max_velocity;
    for (int k = 0; k < 60; ++k) sim.Advance(jerk, params.control_period, &judge);
    for (int k = 0; k < 20; ++k) sim.Advance(Eigen::VectorXd::Zero(4), params.control_period, &judge);
    const double swing = std::hypot(sim.swing_pitch(), sim.swing_roll());
    ComputeForwardKinematics(crane, sim.q(), &kin);
    const Eigen::Vector3d goal = TcpPosition(crane, kin) - Eigen::Vector3d(0, 0, 0.7);  // into the ground
    Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
    int filtered = 0;
    for (int k = 0; k < 1000; ++k) {
      ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
      ApfStepInfo info;
      controller.Step(world, sim.q(), goal, true, u, &info);
      filtered += info.filter.changed;
      sim.Advance(u, params.control_period, &judge);
    }
    const std::string what = name + (sign > 0 ? " +" : " -") + ", swing " +
                             std::to_string(swing) + " rad when the descent began";
    EXPECT_GT(swing, 0.05) << what << ": the jerk must set the grabber swinging";
    EXPECT_GT(filtered, 0) << what << ": the ground must make the filter act";
    EXPECT_LT(judge.stats().min_clearance, params.d_safe + 0.08) << what << ": the claws must have come down near d_safe";
    EXPECT_GE(judge.stats().min_clearance, params.d_safe - 0.004)
        << what << ": " << judge.stats().min_clearance_pair << " at " << judge.stats().min_clearance_time << " s";
  }
}

}  // namespace
}  // namespace craneguard
