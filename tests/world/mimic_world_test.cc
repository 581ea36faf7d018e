// A parallel gripper whose right finger mimics the left one (multiplier -1): the collision world
// places the right finger's cloud and the judge its mesh where the mimic joint puts them, so
// both see it close on an obstacle as the one actuated joint opens the gripper.

#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "craneguard/distance/backend_config.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/judge.h"
#include "craneguard/world/collision_world.h"
#include "test_paths.h"

namespace craneguard {
namespace {

// Fingers 2 × 2 × 10 cm, their centres 10 cm above the palm, at y = +0.05 + q (left) and
// y = -0.05 - q (right, mimicking left_slide with multiplier -1).
constexpr const char* kGripper = R"(<?xml version="1.0"?>
<robot name="gripper">
  <link name="palm"><collision><geometry><box size="0.04 0.06 0.02"/></geometry></collision></link>
  <link name="left_finger"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.02 0.02 0.1"/></geometry></collision></link>
  <link name="right_finger"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.02 0.02 0.1"/></geometry></collision></link>
  <joint name="left_slide" type="prismatic"><parent link="palm"/><child link="left_finger"/>
    <origin xyz="0 0.05 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.05" effort="1" velocity="0.1"/></joint>
  <joint name="right_slide" type="prismatic"><parent link="palm"/><child link="right_finger"/>
    <origin xyz="0 -0.05 0"/><axis xyz="0 1 0"/><limit lower="-0.05" upper="0" effort="1" velocity="0.1"/>
    <mimic joint="left_slide" multiplier="-1"/></joint>
</robot>
)";

// The obstacle: a 10 cm cube centred at (0, -0.3, 0.1); its face towards the gripper is y = -0.25.
// The right finger's outer face is at y = -0.06 - q, so the gap is 0.19 - q.
double Gap(double q) { return 0.19 - q; }

RobotModel Gripper() {
  const std::string dir = test::TempDir("mimic_world");
  std::ofstream(dir + "/gripper.urdf") << kGripper;
  return LoadUrdf(dir + "/gripper.urdf");
}

// The cube's face y = -0.25 as a 5 mm grid of points.
PointCloud CubeFace() {
  PointCloud c;
  c.points.resize(3, 21 * 21);
  for (int i = 0; i < 21; ++i)
    for (int k = 0; k < 21; ++k) c.points.col(i * 21 + k) << -0.05f + 0.005f * i, -0.25f, 0.05f + 0.005f * k;
  return c;
}

TEST(MimicWorld, TheWorldPlacesTheMimicFingerWhereItsLeaderPutsIt) {
  const RobotModel gripper = Gripper();
  ASSERT_EQ(gripper.num_positions(), 1);
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 400;
  CollisionWorld world(gripper, rules, ObjectGeometry{"cube", CubeFace(), nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  const int right = gripper.FindLink("right_finger");
  int pair = -1;
  for (std::size_t i = 0; i < world.pairs().size(); ++i)
    if (world.pairs()[i].name == "right_finger/environment") pair = static_cast<int>(i);
  ASSERT_GE(pair, 0);
  for (const double q : {0.0, 0.02, 0.05}) {
    ASSERT_EQ(world.Update(Eigen::VectorXd::Constant(1, q)), WorldStatus::kOk);
    // Every sample of the right finger lies on its box at y = -0.05 - q.
    const Eigen::Matrix3Xf& cloud = world.link_cloud(right)->surface.cloud.points;
    const Eigen::Isometry3d& X_WL = world.kinematics().X_WL[static_cast<std::size_t>(right)];
    for (Eigen::Index i = 0; i < cloud.cols(); ++i) {
      const Eigen::Vector3d p = X_WL * cloud.col(i).cast<double>();
      ASSERT_LE(std::abs(p.x()), 0.01 + 1e-6);
      ASSERT_LE(std::abs(p.y() - (-0.05 - q)), 0.01 + 1e-6) << "q = " << q;
      ASSERT_LE(std::abs(p.z() - 0.1), 0.05 + 1e-6);
    }
    // Face to face: no nearer than the gap, farther by at most the grid's half diagonal's share.
    const PairResult& r = world.results()[static_cast<std::size_t>(pair)];
    EXPECT_GE(r.distance, Gap(q) - 1e-6) << "q = " << q;
    EXPECT_LE(r.distance, Gap(q) + 1e-4) << "q = " << q;
  }
}

TEST(MimicWorld, TheJudgeMeasuresTheMimicFingerAtItsPose) {
  const RobotModel gripper = Gripper();
  Scene scene;
  SceneObject cube;
  cube.name = "cube";
  cube.type = "box";
  cube.mesh_W = MakeBoxMesh({0.1, 0.1, 0.1});
  cube.mesh_W.vertices.colwise() += Eigen::Vector3d(0, -0.3, 0.1);
  scene.objects.push_back(cube);
  CollisionRules rules;
  rules.allowed = {{"left_finger", "right_finger"}};
  Judge judge(gripper, scene, rules);
  for (const double q : {0.0, 0.03, 0.05}) EXPECT_NEAR(judge.Evaluate(Eigen::VectorXd::Constant(1, q), q), Gap(q), 1e-9) << "q = " << q;
}

}  // namespace
}  // namespace craneguard
