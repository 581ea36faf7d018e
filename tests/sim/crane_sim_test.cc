#include "craneguard/sim/crane_sim.h"

#include <gtest/gtest.h>

#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

Eigen::VectorXd Start(const RobotModel& crane) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q << 0.0, 0.5, -1.2, 0.3, 0, 0;
  SetPlumbPassiveAngles(crane, &q);
  return q;
}

TEST(CraneSim, JointSpeedFollowsTheCommandWithAFirstOrderLag) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  ActuatorParams p;
  p.deadband = 0;
  p.command_delay = 0;
  p.max_acceleration_factor = 100;  // no rate limit here: see the lag alone
  CraneSim sim(crane, Start(crane), p);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  u[0] = 0.1;  // slew
  sim.Advance(u, p.time_constant);
  EXPECT_NEAR(sim.q_dot()[0], 0.1 * (1 - std::exp(-1.0)), 0.002);  // 63 % after one τ
  sim.Advance(u, 10 * p.time_constant);
  EXPECT_NEAR(sim.q_dot()[0], 0.1, 1e-4);
  EXPECT_EQ(sim.q_dot()[1], 0.0);
}

TEST(CraneSim, DeadbandSwallowsSmallCommandsUnlessCompensated) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  ActuatorParams p;
  p.deadband = 0.1;
  p.deadband_compensation = false;
  CraneSim sim(crane, Start(crane), p);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  u[0] = 0.02;  // below 10 % of the slew's 0.349 rad/s
  sim.Advance(u, 1.0);
  EXPECT_EQ(sim.q_dot()[0], 0.0);
  p.deadband_compensation = true;
  CraneSim compensated(crane, Start(crane), p);
  compensated.Advance(u, 2.0);
  EXPECT_NEAR(compensated.q_dot()[0], 0.02, 1e-3);
}

TEST(CraneSim, StopsAtJointLimits) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  CraneSim sim(crane, Start(crane), {});
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  u[3] = 0.3;  // telescope out for 10 s: 3 m asked, 1.2 m available
  sim.Advance(u, 10.0);
  EXPECT_NEAR(sim.q()[crane.joint(crane.FindJoint("telescope")).q_index], 1.2, 1e-12);
}

TEST(CraneSim, GrabberHangsPlumbAtRestAndSwingsWhenTheTcpAccelerates) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  ActuatorParams p;
  p.pendulum_damping = 0.05;
  CraneSim sim(crane, Start(crane), p);
  sim.Advance(Eigen::VectorXd::Zero(4), 1.0);
  EXPECT_NEAR(sim.swing_pitch(), 0.0, 1e-9);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  u[3] = 0.3;  // the telescope pushes the TCP forward
  sim.Advance(u, 0.5);
  sim.Advance(Eigen::VectorXd::Zero(4), 0.3);  // and stops: the load swings on
  double biggest = 0;
  for (int i = 0; i < 300; ++i) {
    sim.Advance(Eigen::VectorXd::Zero(4), 0.01);
    biggest = std::max(biggest, std::abs(sim.swing_pitch()));
  }
  EXPECT_GT(biggest, 0.01);
  EXPECT_LT(biggest, 0.5);
  EXPECT_LT(std::abs(sim.swing_roll()), 1e-6);  // a push along the boom does not roll it
}

}  // namespace
}  // namespace craneguard
