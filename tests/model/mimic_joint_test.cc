// Mimic joints (URDF <mimic>): a joint that follows its leader, q = multiplier · q_leader + offset,
// in the loaded model, the forward kinematics and the Jacobians; chains resolved, loops refused.
// The expected poses are composed by hand from the URDFs' joint origins, not by the library.

#include <cmath>
#include <fstream>
#include <limits>
#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string RobotiqUrdf() { return test::SourcePath("tests/data/robotiq_2f_85/robotiq_c2_model.urdf"); }

// A URDF <origin xyz="x y z" rpy="r p y">: the translation, and R = Rz(y)·Ry(p)·Rx(r) written out.
Eigen::Isometry3d Origin(double x, double y, double z, double roll, double pitch, double yaw) {
  const double cr = std::cos(roll), sr = std::sin(roll), cp = std::cos(pitch), sp = std::sin(pitch);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  Eigen::Matrix3d R;
  R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() << x, y, z;
  return X;
}

// A revolute joint about its frame's x axis (every joint of the gripper has axis="1 0 0").
Eigen::Isometry3d AboutX(double a) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return X;
}

// Every link of the Robotiq 2F-85 at leader angle q, from robotiq_c2_model.urdf's origins.
std::map<std::string, Eigen::Isometry3d> RobotiqByHand(double q) {
  std::map<std::string, Eigen::Isometry3d> X;
  X["robotiq_85_adapter_link"] = Eigen::Isometry3d::Identity();
  X["robotiq_85_base_link"] = Origin(.0085, 0, -.0041, 0, 0, 0);
  const Eigen::Isometry3d& base = X["robotiq_85_base_link"];
  X["robotiq_85_left_knuckle_link"] = base * Origin(.04191, .0306, 0, -1.5707, 1.5707, 0) * AboutX(q);
  X["robotiq_85_right_knuckle_link"] = base * Origin(.04191, -.0306, 0, 1.5707, -1.5707, 0) * AboutX(1 * q);
  X["robotiq_85_left_finger_link"] = X["robotiq_85_left_knuckle_link"] * Origin(0, .00508, .03134, 3.1415, 0, 0);
  X["robotiq_85_right_finger_link"] = X["robotiq_85_right_knuckle_link"] * Origin(0, .00508, .03134, 3.1415, 0, 0);
  X["robotiq_85_left_inner_knuckle_link"] = base * Origin(.04843, .0127, 0, 1.5707, 1.5707, 0) * AboutX(q);
  X["robotiq_85_right_inner_knuckle_link"] = base * Origin(.04843, -.0127, 0, -1.5707, -1.5707, 0) * AboutX(q);
  X["robotiq_85_left_finger_tip_link"] = X["robotiq_85_left_inner_knuckle_link"] * Origin(0, .04196, -.0388, 0, 0, 0) * AboutX(-1 * q);
  X["robotiq_85_right_finger_tip_link"] = X["robotiq_85_right_inner_knuckle_link"] * Origin(0, .04196, -.0388, 0, 0, 0) * AboutX(-1 * q);
  return X;
}

TEST(MimicJoints, Robotiq2F85HasOneCoordinateAndFiveJointsFollowingIt) {
  const RobotModel g = LoadUrdf(RobotiqUrdf(), {.load_geometry = false});
  EXPECT_EQ(g.num_positions(), 1);
  EXPECT_EQ(g.num_actuated(), 1);
  const Joint& leader = g.joint(g.FindJoint("robotiq_85_left_knuckle_joint"));
  EXPECT_FALSE(leader.is_mimic());
  EXPECT_EQ(leader.q_index, 0);
  EXPECT_EQ(leader.actuated_index, 0);
  const std::map<std::string, double> multipliers = {
      {"robotiq_85_right_knuckle_joint", 1.0}, {"robotiq_85_left_inner_knuckle_joint", 1.0},
      {"robotiq_85_right_inner_knuckle_joint", 1.0}, {"robotiq_85_left_finger_tip_joint", -1.0},
      {"robotiq_85_right_finger_tip_joint", -1.0}};
  for (const auto& [name, m] : multipliers) {
    const Joint& j = g.joint(g.FindJoint(name));
    EXPECT_TRUE(j.is_mimic()) << name;
    EXPECT_EQ(j.mimic_joint, "robotiq_85_left_knuckle_joint") << name;
    EXPECT_EQ(j.q_index, -1) << name << ": a mimic joint is no coordinate of q";
    EXPECT_EQ(j.actuated_index, -1) << name;
    EXPECT_EQ(j.source_q_index, 0) << name;
    EXPECT_EQ(j.source_multiplier, m) << name;
    EXPECT_EQ(j.source_offset, 0.0) << name;
  }
  // The finger tips follow with -1 over [0, 0.8575] but are limited to [0, 1.5707] in the file:
  // limits that hold only at 0 contradict the multiplier, so they are left out (said) and the
  // gripper keeps its whole stroke; the other mimics' limits contain their range.
  ASSERT_EQ(g.warnings().size(), 2u);
  EXPECT_THAT(g.warnings()[0], AllOf(HasSubstr("finger_tip_joint' reaches [-0.8575, 0]"), HasSubstr("own limits [0, 1.5707]"),
                                     HasSubstr("contradict its multiplier -1"), HasSubstr("left out")));
  EXPECT_EQ(leader.lower, 0.0);
  EXPECT_EQ(leader.upper, 0.8575);
  EXPECT_EQ(leader.max_velocity, 2.0);
  EXPECT_TRUE(leader.narrowed_by.empty());
}

TEST(MimicJoints, Robotiq2F85LinkPosesEqualTheOnesComposedByHand) {
  const RobotModel g = LoadUrdf(RobotiqUrdf(), {.load_geometry = false});
  KinematicsData data(g);
  for (const double q : {0.0, 0.3, 0.8}) {
    ASSERT_EQ(ComputeForwardKinematics(g, Eigen::VectorXd::Constant(1, q), &data), KinematicsStatus::kOk);
    const auto expected = RobotiqByHand(q);
    ASSERT_EQ(expected.size(), static_cast<std::size_t>(g.num_links()));
    for (const auto& [name, X] : expected) {
      const int l = g.FindLink(name);
      ASSERT_GE(l, 0) << name;
      const Eigen::Isometry3d& got = data.X_WL[static_cast<std::size_t>(l)];
      EXPECT_LT((got.translation() - X.translation()).norm(), 1e-12) << name << " at q = " << q;
      EXPECT_LT((got.linear() - X.linear()).norm(), 1e-9) << name << " at q = " << q;
    }
  }
  // The parallelogram: the finger tips keep their orientation (the tip joint turns back by the
  // inner knuckle's angle) while they travel 4 cm between open and closed.
  ASSERT_EQ(ComputeForwardKinematics(g, Eigen::VectorXd::Constant(1, 0.0), &data), KinematicsStatus::kOk);
  const int tip = g.FindLink("robotiq_85_left_finger_tip_link");
  const Eigen::Isometry3d open = data.X_WL[static_cast<std::size_t>(tip)];
  ASSERT_EQ(ComputeForwardKinematics(g, Eigen::VectorXd::Constant(1, 0.8), &data), KinematicsStatus::kOk);
  const Eigen::Isometry3d closed = data.X_WL[static_cast<std::size_t>(tip)];
  EXPECT_LT((open.linear() - closed.linear()).norm(), 1e-9);
  EXPECT_GT((open.translation() - closed.translation()).norm(), 0.02);
}

// d/dq of a point on every link, by central differences of the hand-composed poses: the leader's
// Jacobian column carries every mimic joint's motion times its multiplier.
TEST(MimicJoints, Robotiq2F85JacobianCarriesTheMimicJointsMotion) {
  const RobotModel g = LoadUrdf(RobotiqUrdf(), {.load_geometry = false});
  KinematicsData data(g);
  const double q = 0.4, h = 1e-6;
  ASSERT_EQ(ComputeForwardKinematics(g, Eigen::VectorXd::Constant(1, q), &data), KinematicsStatus::kOk);
  const auto plus = RobotiqByHand(q + h), minus = RobotiqByHand(q - h);
  const Eigen::Vector3d p_L(0.01, -0.02, 0.03);
  for (const auto& [name, X] : RobotiqByHand(q)) {
    const int l = g.FindLink(name);
    const Eigen::Vector3d v = (plus.at(name) * p_L - minus.at(name) * p_L) / (2 * h);
    for (const JacobianColumns columns : {JacobianColumns::kActuated, JacobianColumns::kAll}) {
      Eigen::Matrix3Xd J(3, 1);
      ASSERT_EQ(ComputePointJacobian(g, data, l, X * p_L, columns, J), KinematicsStatus::kOk);
      EXPECT_LT((J.col(0) - v).norm(), 1e-8) << name << "\n" << J.transpose() << "\n" << v.transpose();
    }
  }
}

std::string WriteUrdf(const std::string& dir, const std::string& name, const std::string& body) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << "<?xml version=\"1.0\"?>\n<robot name=\"t\">\n" << body << "</robot>\n";
  return path;
}

std::string LoadErrorMessage(const std::string& path) {
  try {
    LoadUrdf(path, {.load_geometry = false});
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}

// lead turns b about z at (1, 0, 0); mid (b → c, at 1 m along b) mimics lead with -0.5 and
// 0.2 rad; last (c → d, a slide along c's x at 1 m) mimics mid with 2 and 0.1 m:
// q_last = 2 · (-0.5 · q + 0.2) + 0.1 = -q + 0.5.
constexpr const char* kChain = R"(
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="lead" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="mid" type="revolute"><parent link="b"/><child link="c"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/><mimic joint="lead" multiplier="-0.5" offset="0.2"/></joint>
  <joint name="last" type="prismatic"><parent link="c"/><child link="d"/><origin xyz="1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="3" effort="1" velocity="1"/><mimic joint="mid" multiplier="2" offset="0.1"/></joint>
)";

TEST(MimicJoints, AChainOfMimicsResolvesToTheIndependentJoint) {
  const std::string dir = test::TempDir("mimic_chain");
  const RobotModel m = LoadUrdf(WriteUrdf(dir, "chain.urdf", kChain), {.load_geometry = false});
  ASSERT_EQ(m.num_positions(), 1);
  const Joint& last = m.joint(m.FindJoint("last"));
  EXPECT_EQ(last.mimic_joint, "mid");
  EXPECT_EQ(last.source_q_index, 0);
  EXPECT_DOUBLE_EQ(last.source_multiplier, -1.0);
  EXPECT_DOUBLE_EQ(last.source_offset, 0.5);

  KinematicsData data(m);
  const int d = m.FindLink("d");
  for (const double q : {-0.7, 0.0, 0.9}) {
    ASSERT_EQ(ComputeForwardKinematics(m, Eigen::VectorXd::Constant(1, q), &data), KinematicsStatus::kOk);
    // In the plane: c sits at (1 + cos q, sin q), turned by q + (-0.5 q + 0.2); d is 1 + (-q + 0.5)
    // further along c's x.
    const double phi = 0.5 * q + 0.2, length = 1.5 - q;
    const Eigen::Vector3d p(1 + std::cos(q) + length * std::cos(phi), std::sin(q) + length * std::sin(phi), 0);
    EXPECT_LT((data.X_WL[static_cast<std::size_t>(d)].translation() - p).norm(), 1e-12) << q;
    // dp/dq by hand: c's velocity, the slide shortening (-1) along φ, and φ turning at 0.5.
    const Eigen::Vector3d v(-std::sin(q) - std::cos(phi) - 0.5 * length * std::sin(phi),
                            std::cos(q) - std::sin(phi) + 0.5 * length * std::cos(phi), 0);
    Eigen::Matrix3Xd J(3, 1);
    ASSERT_EQ(ComputePointJacobian(m, data, d, p, JacobianColumns::kActuated, J), KinematicsStatus::kOk);
    EXPECT_LT((J.col(0) - v).norm(), 1e-12) << q;
  }
}

// A mimic joint's stop stops its leader: the leader's range and speed are narrowed so the mimic
// stays within its own limits (q_triple = 3 q within [-2, 2] → q within [-2/3, 2/3]; 3 q_dot
// within 2 → q_dot within 2/3), the declared ones kept beside them; no warning, it is enforced.
TEST(MimicJoints, ALeaderIsNarrowedSoItsMimicsKeepTheirOwnLimits) {
  const std::string dir = test::TempDir("mimic_limits");
  const RobotModel m = LoadUrdf(WriteUrdf(dir, "fast.urdf", R"(
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="lead" type="revolute"><parent link="a"/><child link="b"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="triple" type="revolute"><parent link="b"/><child link="c"/><limit lower="-2" upper="2" effort="1" velocity="2"/>
    <mimic joint="lead" multiplier="3"/></joint>
  <joint name="shifted" type="prismatic"><parent link="c"/><child link="d"/><limit lower="0" upper="1" effort="1" velocity="5"/>
    <mimic joint="lead" multiplier="-1" offset="0.5"/></joint>
)"), {.load_geometry = false});
  EXPECT_TRUE(m.warnings().empty()) << m.warnings().front();
  const Joint& lead = m.joint(m.FindJoint("lead"));
  // triple: [-2/3, 2/3]; shifted = 0.5 - q within [0, 1]: q within [-0.5, 0.5].
  EXPECT_DOUBLE_EQ(lead.lower, -0.5);
  EXPECT_DOUBLE_EQ(lead.upper, 0.5);
  EXPECT_DOUBLE_EQ(lead.max_velocity, 2.0 / 3.0);
  EXPECT_EQ(lead.declared_lower, -1.0);
  EXPECT_EQ(lead.declared_upper, 1.0);
  EXPECT_EQ(lead.declared_max_velocity, 1.0);
  EXPECT_THAT(lead.narrowed_by, ::testing::ElementsAre("triple", "shifted"));
  EXPECT_DOUBLE_EQ(m.lower_limits()[0], -0.5);
  EXPECT_DOUBLE_EQ(m.upper_limits()[0], 0.5);
  EXPECT_DOUBLE_EQ(m.velocity_limits()[0], 2.0 / 3.0);
  // Over the range in force every mimic keeps its own limits.
  for (const double q : {lead.lower, lead.upper}) {
    for (const char* name : {"triple", "shifted"}) {
      const Joint& j = m.joint(m.FindJoint(name));
      const double p = j.Position(Eigen::VectorXd::Constant(1, q));
      EXPECT_GE(p, j.lower - 1e-12) << name << " at q = " << q;
      EXPECT_LE(p, j.upper + 1e-12) << name << " at q = " << q;
    }
  }
  // Within both: nothing narrowed, no warning.
  const RobotModel chain = LoadUrdf(WriteUrdf(dir, "chain.urdf", kChain), {.load_geometry = false});
  EXPECT_TRUE(chain.warnings().empty()) << chain.warnings().front();
  EXPECT_TRUE(chain.joint(chain.FindJoint("lead")).narrowed_by.empty());
  EXPECT_EQ(chain.joint(chain.FindJoint("lead")).lower, -2.0);
}

// Mimics that each leave the leader a range but together none: an error naming the file and joints.
TEST(MimicJoints, MimicsThatTogetherLeaveTheLeaderNoRangeAreRefused) {
  const std::string dir = test::TempDir("mimic_no_range");
  const std::string path = WriteUrdf(dir, "none.urdf", R"(
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="lead" type="revolute"><parent link="a"/><child link="b"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="low" type="revolute"><parent link="b"/><child link="c"/><limit lower="-1" upper="-0.5" effort="1" velocity="1"/>
    <mimic joint="lead"/></joint>
  <joint name="high" type="revolute"><parent link="c"/><child link="d"/><limit lower="0.5" upper="1" effort="1" velocity="1"/>
    <mimic joint="lead"/></joint>
)");
  EXPECT_THAT(LoadErrorMessage(path), AllOf(HasSubstr("none.urdf"), HasSubstr("following 'lead' leave it no range"), HasSubstr("'high'")));
}

TEST(MimicJoints, LoopsSelfMimicsAndFixedLeadersAreRefusedNamingFileAndJoint) {
  const std::string dir = test::TempDir("mimic_refused");
  const std::string lead = R"(
  <joint name="lead" type="revolute"><parent link="a"/><child link="b"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
)";
  const std::string links = R"(<link name="a"/><link name="b"/><link name="c"/>)" + lead;       // one more joint
  const std::string links4 = R"(<link name="a"/><link name="b"/><link name="c"/><link name="d"/>)" + lead;  // two more
  auto joint = [](const char* name, const char* parent, const char* child, const char* mimic, const char* type = "revolute") {
    return std::string("  <joint name=\"") + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" +
           child + "\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>" + mimic + "</joint>\n";
  };
  // Line 5 is the first joint after `links`.
  const std::string self = WriteUrdf(dir, "self.urdf", links + joint("x", "b", "c", R"(<mimic joint="x"/>)"));
  EXPECT_THAT(LoadErrorMessage(self), AllOf(HasSubstr("self.urdf:5"), HasSubstr("joint 'x' mimics itself")));

  const std::string two = WriteUrdf(dir, "two.urdf", links4 + joint("x", "b", "c", R"(<mimic joint="y"/>)") +
                                                         joint("y", "c", "d", R"(<mimic joint="x"/>)"));
  EXPECT_THAT(LoadErrorMessage(two), AllOf(HasSubstr("two.urdf:"), HasSubstr("comes back on itself"), HasSubstr("x -> y -> x")));

  const std::string into = WriteUrdf(dir, "into.urdf", R"(
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
)" + joint("w", "a", "b", R"(<mimic joint="x"/>)") + joint("x", "b", "c", R"(<mimic joint="y"/>)") +
                                                           joint("y", "c", "d", R"(<mimic joint="x"/>)"));
  EXPECT_THAT(LoadErrorMessage(into), AllOf(HasSubstr("into.urdf:"), HasSubstr("comes back on itself")));

  const std::string fixed = WriteUrdf(dir, "fixed.urdf", links4 + joint("bolt", "b", "c", "", "fixed") +
                                                             joint("x", "c", "d", R"(<mimic joint="bolt"/>)"));
  EXPECT_THAT(LoadErrorMessage(fixed), AllOf(HasSubstr("fixed.urdf:6"), HasSubstr("'x' mimics 'bolt', a fixed joint")));

  const std::string ghost = WriteUrdf(dir, "ghost.urdf", links + joint("x", "b", "c", R"(<mimic joint="nobody"/>)"));
  EXPECT_THAT(LoadErrorMessage(ghost), AllOf(HasSubstr("ghost.urdf:5"), HasSubstr("'x'"), HasSubstr("nobody"), HasSubstr("names no joint")));

  const std::string passive = WriteUrdf(dir, "passive.urdf", links + joint("x", "b", "c", R"(<mimic joint="lead"/>)") +
                                                                 "  <craneguard><passive joint=\"x\"/></craneguard>\n");
  EXPECT_THAT(LoadErrorMessage(passive), AllOf(HasSubstr("passive.urdf:5"), HasSubstr("'x' mimics 'lead' and cannot also be passive")));
}

// Built without a URDF: the model refuses the same mistakes.
TEST(MimicJoints, TheModelRefusesAMimicOfItselfOrOfNoJoint) {
  auto build = [](const std::string& leader) {
    Joint j;
    j.name = "x";
    j.type = JointType::kRevolute;
    j.parent_link = 0;
    j.child_link = 1;
    j.axis_J = Eigen::Vector3d::UnitZ();
    j.mimic_joint = leader;
    return RobotModel("t", {Link{"a"}, Link{"b"}}, {j}, "");
  };
  EXPECT_THROW(
      {
        try {
          build("x");
        } catch (const ArgumentError& e) {
          EXPECT_THAT(e.what(), HasSubstr("joint 'x' mimics itself"));
          throw;
        }
      },
      ArgumentError);
  EXPECT_THROW(build("nobody"), ArgumentError);
}

}  // namespace
}  // namespace craneguard
