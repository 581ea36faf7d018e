#include "craneguard/kinematics/kinematics.h"

#include <random>

#include <gtest/gtest.h>

#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

Eigen::VectorXd RandomConfiguration(const RobotModel& model, std::mt19937* rng) {
  Eigen::VectorXd q(model.num_positions());
  for (int i = 0; i < model.num_positions(); ++i) {
    const Joint& j = model.joint(model.joint_of_position(i));
    const double lo = std::isfinite(j.lower) ? j.lower : -M_PI, hi = std::isfinite(j.upper) ? j.upper : M_PI;
    q[i] = std::uniform_real_distribution<double>(lo, hi)(*rng);
  }
  return q;
}

Eigen::Vector3d PointOf(const RobotModel& model, const Eigen::VectorXd& q, int link, const Eigen::Vector3d& p_L) {
  KinematicsData data(model);
  EXPECT_EQ(ComputeForwardKinematics(model, q, &data), KinematicsStatus::kOk);
  return data.X_WL[static_cast<std::size_t>(link)] * p_L;
}

// Central differences over every movable joint: column i of the full point Jacobian.
Eigen::Matrix3Xd NumericalJacobian(const RobotModel& model, const Eigen::VectorXd& q, int link, const Eigen::Vector3d& p_L) {
  const double h = 1e-6;
  Eigen::Matrix3Xd J(3, model.num_positions());
  for (int i = 0; i < model.num_positions(); ++i) {
    Eigen::VectorXd qp = q, qm = q;
    qp[i] += h;
    qm[i] -= h;
    J.col(i) = (PointOf(model, qp, link, p_L) - PointOf(model, qm, link, p_L)) / (2 * h);
  }
  return J;
}

TEST(ForwardKinematics, CraneAtZeroHasItsTcpAtTheDesignReach) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  ASSERT_EQ(ComputeForwardKinematics(crane, Eigen::VectorXd::Zero(6), &data), KinematicsStatus::kOk);
  // 0.10 pivot offset + 2.00 boom + 0.40 telescope origin + 1.50 to the pin; 0.50 + 1.10 high.
  EXPECT_TRUE(TcpPosition(crane, data).isApprox(Eigen::Vector3d(4.0, 0, 1.6), 1e-12));

  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[crane.joint(crane.FindJoint("slew")).q_index] = M_PI / 2;
  q[crane.joint(crane.FindJoint("telescope")).q_index] = 1.2;
  ASSERT_EQ(ComputeForwardKinematics(crane, q, &data), KinematicsStatus::kOk);
  EXPECT_TRUE(TcpPosition(crane, data).isApprox(Eigen::Vector3d(0, 5.2, 1.6), 1e-12));

  q.setZero();
  q[crane.joint(crane.FindJoint("lift")).q_index] = M_PI / 2;  // positive lift raises the boom
  ASSERT_EQ(ComputeForwardKinematics(crane, q, &data), KinematicsStatus::kOk);
  EXPECT_TRUE(TcpPosition(crane, data).isApprox(Eigen::Vector3d(0.1, 0, 1.6 + 3.9), 1e-12));
}

TEST(ForwardKinematics, RejectsWrongSizeAndNonFiniteJointVectors) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  EXPECT_EQ(ComputeForwardKinematics(crane, Eigen::VectorXd::Zero(4), &data), KinematicsStatus::kWrongSize);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[2] = std::nan("");
  EXPECT_EQ(ComputeForwardKinematics(crane, q, &data), KinematicsStatus::kNonFinite);
}

class JacobianTest : public ::testing::TestWithParam<std::string> {};

TEST_P(JacobianTest, PointJacobiansMatchFiniteDifferences) {
  if (GetParam() != test::CraneUrdf()) CG_SKIP_WITHOUT_TESTDATA();
  const RobotModel model = LoadUrdf(GetParam(), {.load_geometry = false});
  std::mt19937 rng(42);
  KinematicsData data(model);
  Eigen::Matrix3Xd J_all(3, model.num_positions()), J_act(3, model.num_actuated());
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = RandomConfiguration(model, &rng);
    ASSERT_EQ(ComputeForwardKinematics(model, q, &data), KinematicsStatus::kOk);
    for (int link = 0; link < model.num_links(); ++link) {
      const Eigen::Vector3d p_L = Eigen::Vector3d::Random();
      const Eigen::Vector3d p_W = data.X_WL[static_cast<std::size_t>(link)] * p_L;
      ASSERT_EQ(ComputePointJacobian(model, data, link, p_W, JacobianColumns::kAll, J_all), KinematicsStatus::kOk);
      const Eigen::Matrix3Xd J_num = NumericalJacobian(model, q, link, p_L);
      EXPECT_LT((J_all - J_num).cwiseAbs().maxCoeff(), 1e-6) << model.link(link).name << " trial " << trial;
      // The actuated Jacobian is the full one without the passive joints' columns.
      ASSERT_EQ(ComputePointJacobian(model, data, link, p_W, JacobianColumns::kActuated, J_act), KinematicsStatus::kOk);
      for (int i = 0; i < model.num_positions(); ++i) {
        const Joint& j = model.joint(model.joint_of_position(i));
        if (j.actuated_index >= 0) EXPECT_EQ(J_act.col(j.actuated_index), J_all.col(i));
      }
    }
    Eigen::Matrix3Xd J_G(3, model.num_actuated());
    ASSERT_EQ(ComputeTcpJacobian(model, data, J_G), KinematicsStatus::kOk);
    const Eigen::Matrix3Xd J_G_num = NumericalJacobian(model, q, model.tcp_link(), Eigen::Vector3d::Zero());
    for (int i = 0; i < model.num_positions(); ++i) {
      const Joint& j = model.joint(model.joint_of_position(i));
      if (j.actuated_index >= 0) EXPECT_LT((J_G.col(j.actuated_index) - J_G_num.col(i)).cwiseAbs().maxCoeff(), 1e-6);
      else EXPECT_LT(J_G_num.col(i).norm(), 1e-9) << "a passive joint moved the TCP";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, JacobianTest, ::testing::Values(test::CraneUrdf(), test::Ur5Urdf()),
                         [](const auto& info) { return info.index == 0 ? std::string("crane") : std::string("ur5"); });

TEST(PointJacobian, ChecksLinkAndColumnCount) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  ComputeForwardKinematics(crane, Eigen::VectorXd::Zero(6), &data);
  Eigen::Matrix3Xd J(3, 4);
  EXPECT_EQ(ComputePointJacobian(crane, data, 99, Eigen::Vector3d::Zero(), JacobianColumns::kActuated, J),
            KinematicsStatus::kBadLink);
  EXPECT_EQ(ComputePointJacobian(crane, data, 0, Eigen::Vector3d::Zero(), JacobianColumns::kAll, J),
            KinematicsStatus::kWrongSize);
}

}  // namespace
}  // namespace craneguard
