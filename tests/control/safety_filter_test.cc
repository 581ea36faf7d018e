// The safety filter: its stop prediction is the simulator's motion, and in closed loop with
// slow, delayed hydraulics it keeps every point out of d_safe.

#include "craneguard/control/safety_filter.h"

#include <gtest/gtest.h>

#include "craneguard/control/apf_controller.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/crane_sim.h"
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
  for (int k = 0; k < 1500; ++k) {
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

}  // namespace
}  // namespace craneguard
