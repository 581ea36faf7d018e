// Moving bodies: where they stand over time, and the scene's `moving:` list checked as a hostile
// file would be.

#include "craneguard/environment/moving_body.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/environment/scene.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(MovingBody, StandsAtItsEndsAndMovesStraightBetweenWaypoints) {
  MovingBody b;
  b.yaw = M_PI / 2;
  b.path = {{1.0, {0, 0, 0}}, {3.0, {2, 0, 0}}, {4.0, {2, 1, 0}}};
  EXPECT_TRUE(b.X_WB(0.0).translation().isApprox(Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(b.X_WB(2.0).translation().isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(b.X_WB(3.5).translation().isApprox(Eigen::Vector3d(2, 0.5, 0)));
  EXPECT_TRUE(b.X_WB(9.0).translation().isApprox(Eigen::Vector3d(2, 1, 0)));
  EXPECT_TRUE((b.X_WB(2.0).linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_DOUBLE_EQ(b.PeakSpeed(), 1.0);
  b.appear_s = 1;
  b.disappear_s = 2;
  EXPECT_FALSE(b.PresentAt(0.5));
  EXPECT_TRUE(b.PresentAt(1.0));
  EXPECT_FALSE(b.PresentAt(2.0));
  // The mesh stands on its base: from z = 0 to its height.
  const TriangleMesh m = MovingBodyMesh(b.size);
  EXPECT_NEAR(m.BoundsMin().z(), 0.0, 1e-12);
  EXPECT_NEAR(m.BoundsMax().z(), 1.8, 1e-12);
}

std::string SceneWith(const std::string& name, const std::string& moving) {
  const std::string path = test::TempDir("moving_body") + "/" + name + ".yaml";
  std::ofstream(path) << "scene:\n  objects:\n    - {name: floor, type: box, size: [10, 10, 0.1], pose: {xyz: [0, 0, -0.05]}}\n"
                      << "  moving:\n" << moving;
  return path;
}

TEST(MovingBody, TheScenesListLoadsWithItsDefaults) {
  const Scene s = LoadScene(SceneWith("ok", "    - {name: w, kind: person, path: [{t: 0, p: [1, 0, 0]}, {t: 2, p: [3, 0, 0]}]}\n"
                                            "    - {kind: vehicle, path: [{t: 5, p: [0, 4, 0]}], appear: 5, disappear: 20}\n"
                                            "    - {name: pallets, kind: stack, size: [1.2, 0.8, 1.0], path: [{t: 0, p: [0, -3, 0]}], disappear: 8}\n"));
  ASSERT_EQ(s.moving.size(), 3u);
  EXPECT_EQ(s.moving[0].name, "w");
  EXPECT_EQ(s.moving[0].kind, MovingKind::kPerson);
  EXPECT_TRUE(s.moving[0].size.isApprox(Eigen::Vector3d(0.5, 0.3, 1.8)));
  EXPECT_EQ(s.moving[1].name, "moving1");
  EXPECT_TRUE(s.moving[1].size.isApprox(Eigen::Vector3d(4.5, 2.0, 2.5)));
  EXPECT_FALSE(s.moving[1].PresentAt(4.9));
  EXPECT_TRUE(s.moving[1].PresentAt(5.0));
  EXPECT_FALSE(s.moving[2].PresentAt(8.0));
  EXPECT_FALSE(s.moving[2].mesh_B.empty());
}

TEST(MovingBody, ABadListIsRefusedNamingTheKey) {
  struct Case {
    const char* name;
    const char* moving;
    const char* key;
    const char* says;
  };
  const Case cases[] = {
      {"fast", "    - {kind: person, path: [{t: 0, p: [0, 0, 0]}, {t: 1, p: [2, 0, 0]}]}\n", "moving[0].path", "at most 1.6"},
      {"fast_truck", "    - {kind: vehicle, path: [{t: 0, p: [0, 0, 0]}, {t: 1, p: [0, 3.5, 0]}]}\n", "moving[0].path", "at most 3"},
      {"order", "    - {kind: person, path: [{t: 2, p: [0, 0, 0]}, {t: 2, p: [1, 0, 0]}]}\n", "path[1].t", "increase strictly"},
      {"kind", "    - {kind: crowd, path: [{t: 0, p: [0, 0, 0]}]}\n", "moving[0].kind", "unknown kind"},
      {"stack", "    - {kind: stack, path: [{t: 0, p: [0, 0, 0]}]}\n", "moving[0].size", "needs its size"},
      {"size", "    - {kind: person, size: [0.5, 0, 1.8], path: [{t: 0, p: [0, 0, 0]}]}\n", "moving[0].size", "[0.05, 30]"},
      {"empty", "    - {kind: person, path: []}\n", "moving[0].path", "1 to 10000"},
      {"nan", "    - {kind: person, path: [{t: 0, p: [.nan, 0, 0]}]}\n", "path[0].p", "finite"},
      {"times", "    - {kind: person, path: [{t: 0, p: [0, 0, 0]}], appear: 5, disappear: 5}\n", "moving[0].disappear", "after appear"},
      {"twice", "    - {name: a, kind: person, path: [{t: 0, p: [0, 0, 0]}]}\n    - {name: a, kind: person, path: [{t: 0, p: [1, 0, 0]}]}\n",
       "moving[1].name", "a second moving body"},
      {"key", "    - {kind: person, speed: 2, path: [{t: 0, p: [0, 0, 0]}]}\n", "speed", ""},
  };
  for (const Case& c : cases) {
    const std::string path = SceneWith(c.name, c.moving);
    try {
      LoadScene(path);
      ADD_FAILURE() << c.name << ": loaded";
    } catch (const LoadError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(path)) << c.name;
      EXPECT_THAT(e.what(), ::testing::HasSubstr(c.key)) << c.name;
      EXPECT_THAT(e.what(), ::testing::HasSubstr(c.says)) << c.name;
    }
  }
}

}  // namespace
}  // namespace craneguard
