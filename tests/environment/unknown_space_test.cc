// Unknown space: the shadow behind observed surfaces is filled, the working area's edge and
// never-observed space are not (the phantoms of the fully conservative map).

#include "craneguard/environment/unknown_space.h"

#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "test_paths.h"

namespace craneguard {
namespace {

int CountIn(const PointCloud& c, const Aabb& box) {
  int n = 0;
  for (Eigen::Index i = 0; i < c.points.cols(); ++i) n += box.Contains(c.points.col(i).cast<double>());
  return n;
}

TEST(UnknownSpace, ShadowBehindTheObstacleIsOccupiedTheAreaEdgeIsNot) {
  const Scene scene = LoadScene(test::SourcePath("models/scenes/paper.yaml"));
  const Scan scan = SimulateScan(scene.CombinedMesh(), scene.scanner);
  EnvironmentOptions options;
  options.processing = scene.processing;
  ASSERT_EQ(options.processing.unknown_space, UnknownSpace::kShadow) << "on by default";
  EnvironmentReport report;
  const EnvironmentModel shadow = BuildEnvironment(scan, options, nullptr, &report);
  options.processing.unknown_space = UnknownSpace::kOff;
  const EnvironmentModel off = BuildEnvironment(scan, options, nullptr);
  options.processing.unknown_space = UnknownSpace::kAll;
  const EnvironmentModel all = BuildEnvironment(scan, options, nullptr);
  EXPECT_GT(report.shadow_points, 0u);
  EXPECT_EQ(shadow.cloud.size(), off.cloud.size() + report.shadow_points);
  // The obstacle's face towards the crane (x = 2.8) is unseen: its shadow is in front of it now.
  const Aabb crane_face{Eigen::Vector3d(2.0, -0.4, 0.2), Eigen::Vector3d(2.85, 0.4, 1.4)};
  EXPECT_EQ(CountIn(off.cloud, crane_face), 0) << "the scan alone has no point on the unseen face";
  EXPECT_GT(CountIn(shadow.cloud, crane_face), 20);
  // Nothing stands above the box: no point may appear in the free air over it, whatever mode.
  const Aabb above{Eigen::Vector3d(2.9, -0.4, 1.7), Eigen::Vector3d(3.7, 0.4, 2.1)};
  EXPECT_EQ(CountIn(shadow.cloud, above), 0);
  // Every point the shadow adds lies behind something seen; the fully conservative map adds more.
  EXPECT_GE(all.cloud.size(), shadow.cloud.size());
  EXPECT_EQ(report.never_observed_cells + report.shadow_points, all.unknown.frontier_cells);
}

TEST(UnknownSpace, ParseNamesTheKey) {
  EXPECT_EQ(ParseUnknownSpace("shadow", "k"), UnknownSpace::kShadow);
  EXPECT_EQ(ParseUnknownSpace("off", "k"), UnknownSpace::kOff);
  try {
    ParseUnknownSpace("maybe", "f.yaml: scenario.environment.unknown_space");
    ADD_FAILURE();
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown_space"), std::string::npos);
  }
}

}  // namespace
}  // namespace craneguard
