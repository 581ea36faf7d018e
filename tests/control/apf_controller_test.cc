#include "craneguard/control/apf_controller.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(ApfEquations, RepulsiveVelocityIsEquationFive) {
  const Eigen::Vector3d n(0, 0.6, 0.8);
  // μ(1/ρ − 1/ρ_O)/ρ² = 0.004 · (10 − 3.333…) / 0.01 = 2.6667 m/s along n̂.
  EXPECT_TRUE(RepulsiveVelocity(0.1, n, 0.004, 0.3).isApprox(n * (0.004 * (10.0 - 1.0 / 0.3) / 0.01), 1e-12));
  EXPECT_NEAR(RepulsiveVelocity(0.1, n, 0.004, 0.3).norm(), 2.6667, 1e-4);
  EXPECT_TRUE(RepulsiveVelocity(0.3, n, 0.004, 0.3).isZero());   // at ρ_O the field vanishes
  EXPECT_TRUE(RepulsiveVelocity(0.31, n, 0.004, 0.3).isZero());  // beyond it, nothing
}

TEST(ApfEquations, BoundSevenKeepsDirectionAndCapsTheLargestComponent) {
  EXPECT_TRUE(BoundVelocity({0.3, -0.8, 0.1}, 0.4).isApprox(Eigen::Vector3d(0.15, -0.4, 0.05), 1e-12));
  EXPECT_EQ(BoundVelocity({0.1, -0.2, 0.3}, 0.4), Eigen::Vector3d(0.1, -0.2, 0.3));
}

TEST(ApfEquations, DampedPseudoInverseIsTheRightInverseForSmallDamping) {
  PointJacobian J(3, 4);
  J << 1, 0.2, -0.3, 0.5, 0, 1.1, 0.4, -0.2, 0.3, 0, 0.9, 0.1;
  const auto Jp = DampedPseudoInverse(J, 1e-8);
  EXPECT_TRUE((J * Jp).isApprox(Eigen::Matrix3d::Identity(), 1e-9));
  const auto Jd = DampedPseudoInverse(J, 0.1);
  const Eigen::Matrix<double, 4, 3> expected = J.transpose() * (J * J.transpose() + 0.01 * Eigen::Matrix3d::Identity()).inverse();
  EXPECT_TRUE(Jd.isApprox(expected, 1e-12));
}

// The crane with one small obstacle cloud placed where the test wants it.
struct Fixture {
  RobotModel crane = LoadUrdf(test::CraneUrdf());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  std::unique_ptr<CollisionWorld> world;

  explicit Fixture(const Eigen::Vector3d& obstacle_W) {
    q << 0.0, 0.5, -1.2, 0.3, 0, 0;
    SetPlumbPassiveAngles(crane, &q);
    PointCloud obstacle;
    obstacle.points.resize(3, 9);
    for (int i = 0; i < 9; ++i) obstacle.points.col(i) = (obstacle_W + Eigen::Vector3d(0.05 * (i % 3), 0.05 * (i / 3), 0)).cast<float>();
    CollisionRules rules;
    rules.self_collision = false;
    rules.points_per_link = 300;
    world = std::make_unique<CollisionWorld>(crane, rules, ObjectGeometry{"obstacle", obstacle, nullptr, nullptr},
                                             CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
    world->Update(q);
  }
};

// Where to put the obstacle so it lies `gap` below the grabber's lowest sampled point.
Eigen::Vector3d BelowTheGrabber(double gap) {
  Fixture probe(Eigen::Vector3d(-5, -5, 0));
  const int grabber = probe.crane.FindLink("grabber");
  const Eigen::Matrix3Xd p_W = probe.world->kinematics().X_WL[static_cast<std::size_t>(grabber)] *
                               probe.world->link_cloud(grabber)->surface.cloud.points.cast<double>();
  Eigen::Index lowest = 0;
  p_W.row(2).minCoeff(&lowest);
  return p_W.col(lowest) - Eigen::Vector3d(0.05, 0.05, gap);
}

ApfParams PaperOnly() {
  ApfParams p;
  p.safety_layer = false;
  p.p_ddot_max = 0;  // no ramp: the paper's equations alone
  p.goal_fade = 0;
  return p;
}

TEST(ApfController, FarFromObstaclesItIsTheTcpPController) {
  Fixture f(Eigen::Vector3d(-5, -5, 0));  // nothing within any margin
  ApfController controller(f.crane, PaperOnly());
  const Eigen::Vector3d p = TcpPosition(f.crane, f.world->kinematics());
  const Eigen::Vector3d goal = p + Eigen::Vector3d(0.1, -0.05, 0.02);
  Eigen::VectorXd u(4);
  ApfStepInfo info;
  controller.Step(*f.world, f.q, goal, true, u, &info);
  EXPECT_TRUE(info.p_dot_goal.isApprox(0.8 * (goal - p), 1e-12));  // eq. (3), k_v = 0.8
  EXPECT_EQ(info.end_effector_points + info.body_points, 0);
  Eigen::Matrix3Xd J_G(3, 4);
  ComputeTcpJacobian(f.crane, f.world->kinematics(), J_G);
  EXPECT_LT((J_G * u - info.p_dot).norm(), 0.01 * info.p_dot.norm());  // eq. (9), up to the damping
}

TEST(ApfController, EndEffectorPointsAddTheirRepulsionToTheTcpVelocity) {
  Fixture f(BelowTheGrabber(0.15));
  ApfController controller(f.crane, PaperOnly());
  const Eigen::Vector3d p = TcpPosition(f.crane, f.world->kinematics());
  Eigen::VectorXd u(4);
  ApfStepInfo info;
  controller.Step(*f.world, f.q, p, true, u, &info);  // goal = here: only the repulsion acts
  ASSERT_GE(info.end_effector_points, 1);
  Eigen::Vector3d expected = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < f.world->pairs().size(); ++i) {
    const auto& r = f.world->results()[i];
    if (r.within_margin() && controller.is_end_effector_link(f.world->pairs()[i].link_a))
      expected += RepulsiveVelocity(r.distance, r.nhat_BA_W, 0.004, 0.3);
  }
  EXPECT_TRUE(info.p_dot_repulse.isApprox(expected, 1e-12));      // eq. (6)
  EXPECT_GT(info.p_dot_repulse.z(), 0.0);                          // pushed up, away from below
  EXPECT_TRUE(info.p_dot.isApprox(BoundVelocity(expected, 0.4), 1e-12));  // eq. (7)
}

TEST(ApfController, NearTheGoalTheRepulsionFadesSoTheGoalIsWhereTheFieldSettles) {
  // The obstacle 0.15 m below the grabber, the goal 5 cm lower than the TCP (still clear): the
  // paper's field pushes the TCP up, away from the goal, and it settles short of it; faded, the
  // attraction wins and the TCP goes down to the goal.
  Fixture f(BelowTheGrabber(0.15));
  const Eigen::Vector3d p = TcpPosition(f.crane, f.world->kinematics());
  Eigen::VectorXd u(4);
  ApfStepInfo paper, faded, far;
  ApfController(f.crane, PaperOnly()).Step(*f.world, f.q, p - Eigen::Vector3d(0, 0, 0.05), true, u, &paper);
  ApfParams fade = PaperOnly();
  fade.goal_fade = 0.3;
  ApfController(f.crane, fade).Step(*f.world, f.q, p - Eigen::Vector3d(0, 0, 0.05), true, u, &faded);
  EXPECT_GT(paper.p_dot.z(), 0.0) << "the paper's field: pushed away from the goal";
  EXPECT_LT(faded.p_dot.z(), 0.0) << "faded: towards the goal";
  EXPECT_TRUE(faded.p_dot_repulse.isApprox(paper.p_dot_repulse * (0.05 / 0.3) * (0.05 / 0.3), 1e-9)) << "by the square of error/goal_fade";
  // Beyond goal_fade from the goal the repulsion is the paper's.
  ApfController(f.crane, fade).Step(*f.world, f.q, p + Eigen::Vector3d(0.4, 0, 0), true, u, &far);
  EXPECT_TRUE(far.p_dot_repulse.isApprox(paper.p_dot_repulse, 1e-12));
}

TEST(ApfController, BodyAvoidanceLiesInTheNullSpaceOfTheTcpJacobian) {
  Fixture probe(Eigen::Vector3d(-5, -5, 0));
  // An obstacle 0.15 m above the middle of the inner boom: a body point, not the end effector.
  const Eigen::Isometry3d& X_WB = probe.world->kinematics().X_WL[static_cast<std::size_t>(probe.crane.FindLink("boom"))];
  Fixture f(X_WB * Eigen::Vector3d(1.0, 0, 0.12 + 0.15));
  ApfParams params = PaperOnly();
  params.mu = 2e-4;  // gentle, so that no joint speed limit rescales the command
  ApfController controller(f.crane, params);
  const Eigen::Vector3d goal = TcpPosition(f.crane, f.world->kinematics()) + Eigen::Vector3d(0.1, 0.1, 0);
  Eigen::VectorXd with(4), without(4);
  ApfStepInfo info;
  controller.Step(*f.world, f.q, goal, true, with, &info);
  ASSERT_GE(info.body_points, 1);
  ASSERT_EQ(info.end_effector_points, 0) << "the TCP task itself must be the same in both runs";
  ASSERT_FALSE(info.velocity_scaled);
  controller.Step(*f.world, f.q, goal, false, without);
  const Eigen::VectorXd body_term = with - without;
  EXPECT_GT(body_term.norm(), 1e-4);
  Eigen::Matrix3Xd J_G(3, 4);
  ComputeTcpJacobian(f.crane, f.world->kinematics(), J_G);
  EXPECT_LT((J_G * body_term).norm(), 1e-9 * (1 + body_term.norm()));  // eq. (11): in N(J_G)
}

TEST(ApfController, RespectsJointPositionAndSpeedLimits) {
  Fixture f(Eigen::Vector3d(-5, -5, 0));
  ApfController controller(f.crane, PaperOnly());
  const int lift = f.crane.joint(f.crane.FindJoint("lift")).q_index;
  Eigen::VectorXd q = f.q;
  q[lift] = f.crane.upper_limits()[lift];
  f.world->Update(q);
  Eigen::VectorXd u(4);
  controller.Step(*f.world, q, TcpPosition(f.crane, f.world->kinematics()) + Eigen::Vector3d(0, 0, 3.0), true, u);
  EXPECT_LE(u[f.crane.joint(f.crane.FindJoint("lift")).actuated_index], 1e-12);  // never past the top
  for (const Joint& j : f.crane.joints())
    if (j.actuated_index >= 0) EXPECT_LE(std::abs(u[j.actuated_index]), j.max_velocity + 1e-12) << j.name;
}

// The telescope at its lower limit, the TCP at its goal: with the joint-limit term the crane
// moves only in the null space of the TCP task, the telescope leaves its band and the TCP stays.
TEST(ApfController, TheJointLimitTermMovesAJointOffItsLimitInTheNullSpaceOnly) {
  Fixture f(Eigen::Vector3d(-5, -5, 0));
  const Joint& telescope = f.crane.joint(f.crane.FindJoint("telescope"));
  Eigen::VectorXd q = f.q;
  q[telescope.q_index] = 0.0;
  f.world->Update(q);
  const Eigen::Vector3d p_WG0 = TcpPosition(f.crane, f.world->kinematics());
  ApfParams params = PaperOnly();
  Eigen::VectorXd u(4);
  ApfStepInfo info;
  ApfController(f.crane, params).Step(*f.world, q, p_WG0, true, u, &info);
  EXPECT_EQ(info.joints_near_limit, 0) << "off by default: the paper's controller";
  EXPECT_LT(u.norm(), 1e-12);

  params.joint_limit_gain = 1.0;
  params.joint_limit_band = 0.1;  // 0.12 m of the telescope's 1.2 m
  ApfController controller(f.crane, params);
  controller.Step(*f.world, q, p_WG0, true, u, &info);
  EXPECT_EQ(info.joints_near_limit, 1) << "only the telescope is inside its band";
  EXPECT_GT(u[telescope.actuated_index], 1e-3);
  Eigen::Matrix3Xd J_G(3, 4);
  ComputeTcpJacobian(f.crane, f.world->kinematics(), J_G);
  EXPECT_LT((J_G * u).norm(), 1e-6 * u.norm()) << "in N(J_G): the TCP does not move";

  // Integrated over 8 s: the telescope comes most of the way to the band's edge (it approaches
  // the edge exponentially, as the push is proportional to the depth in the band), the TCP
  // stays put, and the push fades as the joint leaves the band.
  const double first_push = u[telescope.actuated_index];
  double worst_tcp_drift = 0;
  for (int i = 0; i < 800; ++i) {
    controller.Step(*f.world, q, p_WG0, true, u, &info);
    for (const Joint& j : f.crane.joints())
      if (j.actuated_index >= 0) q[j.q_index] += u[j.actuated_index] * params.control_period;
    f.world->Update(q);
    worst_tcp_drift = std::max(worst_tcp_drift, (TcpPosition(f.crane, f.world->kinematics()) - p_WG0).norm());
  }
  EXPECT_GT(q[telescope.q_index], 0.10) << "most of the way out of the 0.12 m band";
  EXPECT_LE(q[telescope.q_index], 0.12 + 1e-9) << "no farther than the band's edge";
  EXPECT_LT(worst_tcp_drift, 0.005);
  EXPECT_LT(u[telescope.actuated_index], 0.1 * first_push);
}

// Untrusted distance data: the command ramps linearly to zero over stop_ramp_time, never a jump,
// and when the data returns the TCP ramp resumes from what is still commanded.
TEST(ApfController, StopStepRampsTheCommandDownWithoutAJump) {
  Fixture f(Eigen::Vector3d(-5, -5, 0));
  ApfParams params;
  params.stop_ramp_time = 0.3;
  params.control_period = 0.01;
  params.p_ddot_max = 0;  // reach full speed at once, so the ramp starts from a large command
  ApfController controller(f.crane, params);
  const Eigen::Vector3d goal = TcpPosition(f.crane, f.world->kinematics()) + Eigen::Vector3d(1.0, 0.5, 0);
  Eigen::VectorXd u(4);
  controller.Step(*f.world, f.q, goal, true, u);
  const Eigen::VectorXd u0 = u;
  ASSERT_GT(u0.norm(), 0.05);
  Eigen::VectorXd last = u0;
  int cycles = 0;
  bool stopped = false;
  while (!stopped && cycles < 1000) {
    stopped = controller.StopStep(u);
    ++cycles;
    // Each cycle removes 1/30 of the starting command: linear, monotone, no jump.
    EXPECT_NEAR((last - u).norm(), u0.norm() / 30.0, 1e-9) << "cycle " << cycles;
    EXPECT_LE(u.norm(), last.norm() + 1e-12);
    EXPECT_TRUE(u.normalized().isApprox(u0.normalized(), 1e-9) || u.isZero());
    last = u;
  }
  EXPECT_EQ(cycles, 30);
  EXPECT_TRUE(u.isZero());
  EXPECT_TRUE(controller.StopStep(u));  // stays at zero
  EXPECT_TRUE(u.isZero());

  // Data back, with the TCP acceleration limit on: the command restarts from zero gradually.
  ApfParams ramped = params;
  ramped.p_ddot_max = 0.5;
  ApfController c2(f.crane, ramped);
  c2.Step(*f.world, f.q, goal, true, u);
  for (int i = 0; i < 40; ++i) c2.StopStep(u);
  ApfStepInfo info;
  c2.Step(*f.world, f.q, goal, true, u, &info);
  EXPECT_NEAR(info.p_dot.norm(), 0.5 * 0.01, 1e-9) << "resumes from rest, not from the old speed";
}

TEST(ApfParams, BadValuesNameTheKey) {
  const std::string dir = test::TempDir("apf_params");
  for (const auto& [line, key] : std::vector<std::pair<std::string, std::string>>{
           {"mu: -1", "controller.mu"}, {"k_v: 0", "controller.k_v"}, {"d_safe: 0.5", "controller.d_safe"},
           {"gain: 3", "controller.gain"}, {"p_dot_max: .nan", "controller.p_dot_max"},
           {"joint_limit_gain: -1", "controller.joint_limit_gain"}, {"joint_limit_band: 0.5", "controller.joint_limit_band"}}) {
    std::ofstream(dir + "/c.yaml") << "controller:\n  " << line << "\n";
    try {
      LoadApfParams(dir + "/c.yaml");
      ADD_FAILURE() << line;
    } catch (const LoadError& e) {
      EXPECT_THAT(e.what(), ::testing::AllOf(::testing::HasSubstr("c.yaml"), ::testing::HasSubstr(key))) << line;
    }
  }
}

}  // namespace
}  // namespace craneguard
