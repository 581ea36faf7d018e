#include "craneguard/kinematics/inverse_kinematics.h"

#include <gtest/gtest.h>

#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(SolveTcpPosition, ReachesPointsInTheCranesWorkspace) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  for (const Eigen::Vector3d target : {Eigen::Vector3d(2.6, 1.9, 1.5), Eigen::Vector3d(4.4, -0.6, 1.3), Eigen::Vector3d(2.0, -1.5, 2.5)}) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
    q[crane.joint(crane.FindJoint("fold")).q_index] = -1.0;
    EXPECT_LT(SolveTcpPosition(crane, target, &q), 1e-4) << target.transpose();
    ComputeForwardKinematics(crane, q, &data);
    EXPECT_LT((TcpPosition(crane, data) - target).norm(), 1e-4);
    EXPECT_TRUE(((q.array() >= crane.lower_limits().array() - 1e-12) && (q.array() <= crane.upper_limits().array() + 1e-12)).all());
  }
}

TEST(SetPlumbPassiveAngles, HangsTheGrabberVertically) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  q[crane.joint(crane.FindJoint("slew")).q_index] = 0.7;
  q[crane.joint(crane.FindJoint("lift")).q_index] = 0.6;
  q[crane.joint(crane.FindJoint("fold")).q_index] = -1.4;
  SetPlumbPassiveAngles(crane, &q);
  ComputeForwardKinematics(crane, q, &data);
  const Eigen::Matrix3d R_WG = data.X_WL[static_cast<std::size_t>(crane.FindLink("grabber"))].linear();
  EXPECT_NEAR(R_WG.col(2).dot(Eigen::Vector3d::UnitZ()), 1.0, 1e-9);
  // For this crane the pitch hinge cancels the booms' pitch: lift + fold.
  EXPECT_NEAR(q[crane.joint(crane.FindJoint("grabber_swing_pitch")).q_index], 0.6 - 1.4, 1e-9);
  EXPECT_NEAR(q[crane.joint(crane.FindJoint("grabber_swing_roll")).q_index], 0.0, 1e-9);
}

}  // namespace
}  // namespace craneguard
