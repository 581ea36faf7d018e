// The swing allowance bounds how much nearer a point of the swinging grabber comes along a
// direction for every swing within the amplitude: checked against the crane's own kinematics
// turned through a dense grid of swings, for every kind of point (plumb below the hinge, a claw
// tip beside it) and direction (horizontal, vertical, oblique), hanging plumb and tilted.

#include "craneguard/control/swing_allowance.h"

#include <cmath>

#include <gtest/gtest.h>

#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

struct Swinging {
  RobotModel model = LoadUrdf(test::CraneUrdf());
  int pitch = model.joint(model.FindJoint("grabber_swing_pitch")).q_index;
  int roll = model.joint(model.FindJoint("grabber_swing_roll")).q_index;
  int grabber = model.FindLink("grabber");
  Eigen::VectorXd plumb = Eigen::VectorXd::Zero(6);
  Swinging() {
    plumb << 0.4, 0.5, -1.2, 0.3, 0, 0;
    SetPlumbPassiveAngles(model, &plumb);
  }
  // The crane with its grabber turned (b_pitch, b_roll) from plumb, as the simulator swings it.
  Eigen::VectorXd Swung(double b_pitch, double b_roll) const {
    Eigen::VectorXd q = plumb;
    q[pitch] += b_pitch;
    q[roll] += b_roll;
    return q;
  }
  Eigen::Vector3d Point(const Eigen::VectorXd& q, const Eigen::Vector3d& p_L) const {
    KinematicsData kin(model);
    ComputeForwardKinematics(model, q, &kin);
    return kin.X_WL[static_cast<std::size_t>(grabber)] * p_L;
  }
};

TEST(SwingAllowance, BoundsTheApproachOfEveryPointInEveryDirectionForEverySwingWithinTheAmplitude) {
  const Swinging c;
  const std::vector<Eigen::Vector3d> points_L = {
      {0, 0, -0.99},       // plumb below the hinge
      {0.3125, 0, -0.99},  // a claw tip beside the plumb line, along the boom
      {0, 0.16, -0.99},    // beside it, across
      {0.3125, 0.16, -0.42},
      {-0.3125, -0.16, -0.7}};
  const std::vector<Eigen::Vector3d> directions = {
      {0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, -1, 0}, Eigen::Vector3d(1, 1, 1).normalized(), Eigen::Vector3d(-0.3, 0.5, 0.8).normalized()};
  int tight = 0;
  for (const auto& [b0_pitch, b0_roll] : std::vector<std::pair<double, double>>{{0, 0}, {0.08, 0}, {-0.05, 0.07}, {0, -0.12}})
    for (const double A : {0.05, 0.15, 0.3}) {
      if (std::hypot(b0_pitch, b0_roll) > A) continue;  // the amplitude includes where it hangs now
      const Eigen::VectorXd q0 = c.Swung(b0_pitch, b0_roll);
      KinematicsData kin(c.model);
      ComputeForwardKinematics(c.model, q0, &kin);
      const LoadSwing load = LoadSwingOf(c.model, kin, q0);
      ASSERT_TRUE(load.any);
      ASSERT_EQ(load.plane.dims, 2);
      for (const Eigen::Vector3d& p_L : points_L) {
        const Eigen::Vector3d p_W = c.Point(q0, p_L);
        for (const Eigen::Vector3d& n : directions) {
          const SwingAllowance a = SwingAllowanceOf(p_W - load.p_W_hinge, n, load.R_0, load.plane);
          double worst = 0;  // the most it comes nearer over the swings within A
          for (int ring = 1; ring <= 8; ++ring)
            for (int k = 0; k < 96; ++k) {
              const double b = A * ring / 8.0, phase = 2 * M_PI * k / 96.0;
              worst = std::max(worst, -n.dot(c.Point(c.Swung(b * std::cos(phase), b * std::sin(phase)), p_L) - p_W));
            }
          const double bound = a.Approach(A);
          EXPECT_GE(bound, worst - 1e-9) << "tilt (" << b0_pitch << ", " << b0_roll << "), A " << A << ", point " << p_L.transpose()
                                         << ", n " << n.transpose();
          // Not a blanket: within the second-order terms of the truth.
          EXPECT_LE(bound, worst + a.lever * A * A + 5e-4) << "A " << A << ", point " << p_L.transpose() << ", n " << n.transpose();
          tight += bound < worst + 0.005;
        }
      }
    }
  EXPECT_GT(tight, 20) << "the bound should be within 5 mm of the truth in the common cases";
}

// The case a horizontal-only allowance misses: a claw tip 0.31 m beside the plumb line, the
// ground below (n̂ vertical). Tilting 0.11 rad drops it by 2.8 cm.
TEST(SwingAllowance, AClawTipDropsAsTheGrabberTilts) {
  const Swinging c;
  const Eigen::VectorXd q0 = c.plumb;
  KinematicsData kin(c.model);
  ComputeForwardKinematics(c.model, q0, &kin);
  const LoadSwing load = LoadSwingOf(c.model, kin, q0);
  const Eigen::Vector3d tip_L(0.3125, 0, -0.99), up(0, 0, 1);
  const Eigen::Vector3d p_W = c.Point(q0, tip_L);
  double drop = 0;
  for (int k = 0; k < 360; ++k)
    drop = std::max(drop, p_W.z() - c.Point(c.Swung(0.11 * std::cos(k * M_PI / 180), 0.11 * std::sin(k * M_PI / 180)), tip_L).z());
  EXPECT_GT(drop, 0.025);
  const Eigen::Vector3d r_W = p_W - load.p_W_hinge;
  const Eigen::Vector3d n_h(up.x(), up.y(), 0);
  EXPECT_EQ(r_W.norm() * (load.beta.dot(n_h) + 0.11 * n_h.norm()), 0.0) << "a horizontal-only allowance reads nothing";
  EXPECT_GE(SwingAllowanceOf(r_W, up, load.R_0, load.plane).Approach(0.11), drop);
}

}  // namespace
}  // namespace craneguard
