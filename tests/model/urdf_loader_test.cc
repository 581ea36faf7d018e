#include "craneguard/model/urdf_loader.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string LoadErrorMessage(const std::string& path, const UrdfLoadOptions& options = {}) {
  try {
    LoadUrdf(path, options);
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}

std::string WriteUrdf(const std::string& dir, const std::string& name, const std::string& body) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << "<?xml version=\"1.0\"?>\n<robot name=\"t\">\n" << body << "</robot>\n";
  return path;
}

TEST(LoadUrdf, CraneHasFourActuatedAndTwoPassiveJoints) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  EXPECT_EQ(crane.num_positions(), 6);
  EXPECT_EQ(crane.num_actuated(), 4);
  EXPECT_EQ(crane.link(crane.tcp_link()).name, "tcp");
  const std::vector<std::string> actuated = {"slew", "lift", "fold", "telescope"};
  for (std::size_t i = 0; i < actuated.size(); ++i) {
    const Joint& j = crane.joint(crane.FindJoint(actuated[i]));
    EXPECT_FALSE(j.passive) << j.name;
    EXPECT_EQ(j.actuated_index, static_cast<int>(i)) << j.name;
    EXPECT_LT(j.lower, j.upper) << j.name;
    EXPECT_TRUE(std::isfinite(j.max_velocity)) << j.name;
  }
  EXPECT_EQ(crane.joint(crane.FindJoint("telescope")).type, JointType::kPrismatic);
  for (const char* name : {"grabber_swing_pitch", "grabber_swing_roll"}) {
    const Joint& j = crane.joint(crane.FindJoint(name));
    EXPECT_TRUE(j.passive) << name;
    EXPECT_EQ(j.actuated_index, -1) << name;
  }
  // Every part of the crane has a closed mesh to sample.
  for (const char* link : {"base_link", "column", "boom", "jib", "extension", "swing_link", "rotator", "grabber"}) {
    EXPECT_GT(crane.link(crane.FindLink(link)).collision_mesh.num_triangles(), 0u) << link;
  }
  EXPECT_TRUE(crane.warnings().empty());
}

TEST(LoadUrdf, ResolvesPackageUrisOfTheUr5FromItsOwnPackage) {
  CG_SKIP_WITHOUT_TESTDATA();
  const RobotModel ur5 = LoadUrdf(test::Ur5Urdf());
  EXPECT_EQ(ur5.num_positions(), 6);
  EXPECT_EQ(ur5.num_actuated(), 6);
  const Link& upper = ur5.link(ur5.FindLink("upper_arm_link"));
  ASSERT_EQ(upper.collision_sources.size(), 1u);
  EXPECT_EQ(upper.collision_mesh.num_triangles(), 1176u);
  EXPECT_TRUE(std::filesystem::exists(upper.collision_sources[0].path));
}

TEST(LoadUrdf, FindsPackagesOnTheSearchPathAndRosPackagePath) {
  CG_SKIP_WITHOUT_TESTDATA();
  // A copy of the URDF outside its package: the package must come from the search path.
  const std::string dir = test::TempDir("ur5_outside");
  std::filesystem::copy_file(test::Ur5Urdf(), dir + "/ur5.urdf");
  EXPECT_THAT(LoadErrorMessage(dir + "/ur5.urdf", {.use_ros_package_path = false}),
              AllOf(HasSubstr("ur5.urdf"), HasSubstr("package://example-robot-data"), HasSubstr("--package-path")));
  const std::string parent = std::filesystem::path(test::Ur5Root()).parent_path().string();
  EXPECT_EQ(LoadUrdf(dir + "/ur5.urdf", {.package_paths = {parent}}).num_actuated(), 6);
  setenv("ROS_PACKAGE_PATH", ("/nonexistent:" + parent).c_str(), 1);
  EXPECT_EQ(LoadUrdf(dir + "/ur5.urdf").num_actuated(), 6);
  unsetenv("ROS_PACKAGE_PATH");
}

TEST(LoadUrdf, AppliesMeshScaleOriginsAndPrimitives) {
  const std::string dir = test::TempDir("urdf_scale");
  std::filesystem::create_directories(dir + "/m");
  std::filesystem::copy_file(test::SourcePath("models/hiab_xs033/meshes/swing_link.stl"), dir + "/m/part.stl");
  const std::string path = WriteUrdf(dir, "s.urdf", R"(
  <link name="a">
    <collision><origin xyz="1 0 0"/><geometry><mesh filename="m/part.stl" scale="2 2 2"/></geometry></collision>
    <collision><origin xyz="0 5 0"/><geometry><box size="1 1 1"/></geometry></collision>
    <collision><geometry><cylinder radius="0.1" length="1"/></geometry></collision>
    <collision><geometry><sphere radius="0.2"/></geometry></collision>
  </link>)");
  const RobotModel m = LoadUrdf(path);
  const TriangleMesh& mesh = m.link(0).collision_mesh;
  EXPECT_EQ(m.link(0).collision_sources.size(), 4u);
  EXPECT_NEAR(mesh.BoundsMax().y(), 5.5, 1e-9);        // the box, moved by its origin
  EXPECT_NEAR(mesh.BoundsMax().x(), 1.0 + 2 * 0.04, 1e-6);  // the scaled, moved swing link
}

TEST(LoadUrdf, MissingVisualMeshIsAWarningWhenCollisionExists) {
  const std::string dir = test::TempDir("urdf_visual");
  const std::string path = WriteUrdf(dir, "v.urdf", R"(
  <link name="a">
    <visual><geometry><mesh filename="gone.dae"/></geometry></visual>
    <collision><geometry><box size="1 1 1"/></geometry></collision>
  </link>)");
  const RobotModel m = LoadUrdf(path);
  ASSERT_EQ(m.warnings().size(), 1u);
  EXPECT_THAT(m.warnings()[0], HasSubstr("gone.dae"));
}

TEST(LoadUrdf, ErrorsNameTheFileAndWhatIsWrong) {
  const std::string dir = test::TempDir("urdf_errors");
  EXPECT_THAT(LoadErrorMessage(dir + "/none.urdf"), AllOf(HasSubstr("none.urdf"), HasSubstr("no such")));

  const std::string syntax = dir + "/syntax.urdf";
  std::ofstream(syntax) << "<?xml version=\"1.0\"?>\n<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n";
  EXPECT_THAT(LoadErrorMessage(syntax), AllOf(HasSubstr("syntax.urdf:"), HasSubstr("XML")));

  const std::string bad_parent = WriteUrdf(dir, "parent.urdf", R"(
  <link name="a"/><link name="b"/>
  <joint name="j" type="revolute"><parent link="nope"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>)");
  EXPECT_THAT(LoadErrorMessage(bad_parent), AllOf(HasSubstr("parent.urdf"), HasSubstr("not a valid URDF")));

  const std::string missing_mesh = WriteUrdf(dir, "mesh.urdf", R"(
  <link name="a"><collision><geometry><mesh filename="meshes/absent.stl"/></geometry></collision></link>)");
  EXPECT_THAT(LoadErrorMessage(missing_mesh), AllOf(HasSubstr("mesh.urdf"), HasSubstr("absent.stl"), HasSubstr("link 'a'")));

  std::ofstream(dir + "/empty.obj") << "v 0 0 0\n";
  const std::string empty_mesh = WriteUrdf(dir, "empty.urdf", R"(
  <link name="a"><collision><geometry><mesh filename="empty.obj"/></geometry></collision></link>)");
  EXPECT_THAT(LoadErrorMessage(empty_mesh), AllOf(HasSubstr("empty.urdf"), HasSubstr("empty.obj")));

  const std::string passive = WriteUrdf(dir, "passive.urdf", R"(
  <craneguard><passive joint="ghost"/></craneguard>
  <link name="a"/>)");
  EXPECT_THAT(LoadErrorMessage(passive), AllOf(HasSubstr("passive.urdf:4"), HasSubstr("ghost")));

  const std::string floating = WriteUrdf(dir, "floating.urdf", R"(
  <link name="a"/><link name="b"/>
  <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>)");
  EXPECT_THAT(LoadErrorMessage(floating), AllOf(HasSubstr("floating.urdf"), HasSubstr("free"), HasSubstr("not supported")));
}

TEST(LoadUrdf, InvalidGeometryValuesAreErrorsNamingTheLink) {
  const std::string dir = test::TempDir("urdf_geometry");
  struct Case {
    const char* name;
    const char* geometry;
    const char* expect;
  };
  std::ofstream(dir + "/cube.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  for (const Case& c : {Case{"sphere", R"(<sphere radius="-0.5"/>)", "sphere radius"},
                        Case{"sphere_nan", R"(<sphere radius="nan"/>)", "geometry is invalid"},
                        Case{"box", R"(<box size="1 0 1"/>)", "box size y"},
                        Case{"cylinder", R"(<cylinder radius="0.1" length="-2"/>)", "cylinder length"},
                        Case{"scale", R"(<mesh filename="cube.obj" scale="nan 1 1"/>)", "geometry is invalid"},
                        Case{"scale0", R"(<mesh filename="cube.obj" scale="1 0 1"/>)", "mesh scale"},
                        // Lengths no crane has: a unit mistake, and more than a float cloud keeps.
                        Case{"sphere_huge", R"(<sphere radius="1e39"/>)", "at most 1000"},
                        Case{"scale_huge", R"(<mesh filename="cube.obj" scale="1e6 1 1"/>)", "check the scale"}}) {
    const std::string path = WriteUrdf(dir, std::string(c.name) + ".urdf",
                                       std::string("  <link name=\"arm\">\n    <collision><geometry>") + c.geometry +
                                           "</geometry></collision></link>\n");
    EXPECT_THAT(LoadErrorMessage(path), AllOf(HasSubstr(std::string(c.name) + ".urdf:3"), HasSubstr("link 'arm'"), HasSubstr(c.expect)))
        << c.name;
  }
  const std::string velocity = WriteUrdf(dir, "velocity.urdf", R"(
  <link name="a"/><link name="b"/>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="-1"/></joint>
)");
  EXPECT_THAT(LoadErrorMessage(velocity), AllOf(HasSubstr("velocity.urdf:5"), HasSubstr("joint 'j'"), HasSubstr("velocity limit")));
  const std::string axis = WriteUrdf(dir, "axis.urdf", R"(
  <link name="a"/><link name="b"/>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="nan 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
)");
  EXPECT_THAT(LoadErrorMessage(axis), AllOf(HasSubstr("axis.urdf"), HasSubstr("axis element for joint [j]"), HasSubstr("nan")));
}

TEST(LoadUrdf, LengthsBeyondAnyCraneAreErrorsNamingTheJointOrLink) {
  const std::string dir = test::TempDir("urdf_lengths");
  const std::string far_joint = WriteUrdf(dir, "far_joint.urdf", R"(
  <link name="a"/><link name="b"/>
  <joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1e300 0 0"/></joint>
)");
  EXPECT_THAT(LoadErrorMessage(far_joint), AllOf(HasSubstr("far_joint.urdf"), HasSubstr("joint 'j'"), HasSubstr("beyond the 1000")));
  const std::string far_geometry = WriteUrdf(dir, "far_geometry.urdf", R"(
  <link name="a"><collision><origin xyz="0 0 -5000"/><geometry><sphere radius="0.1"/></geometry></collision></link>
)");
  EXPECT_THAT(LoadErrorMessage(far_geometry), AllOf(HasSubstr("far_geometry.urdf:4"), HasSubstr("link 'a'"), HasSubstr("5000")));
  const std::string long_stroke = WriteUrdf(dir, "long_stroke.urdf", R"(
  <link name="a"/><link name="b"/>
  <joint name="ext" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/><limit lower="0" upper="1e9" effort="1" velocity="1"/></joint>
)");
  EXPECT_THAT(LoadErrorMessage(long_stroke), AllOf(HasSubstr("long_stroke.urdf"), HasSubstr("joint 'ext'"), HasSubstr("prismatic limits")));
}

TEST(LoadUrdf, SpecialFilesAreRefused) {
  EXPECT_THAT(LoadErrorMessage("/dev/zero"), AllOf(HasSubstr("/dev/zero"), HasSubstr("not a regular file")));
  const std::string dir = test::TempDir("urdf_dir");
  EXPECT_THAT(LoadErrorMessage(dir), AllOf(HasSubstr(dir), HasSubstr("is a folder")));
}

}  // namespace
}  // namespace craneguard
