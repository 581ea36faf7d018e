// What the crane's lidars would see from a configuration (the look before entering): a point in
// a lidar's field on one of its rows of beams is seen, one between two rows, above its field, beyond its range or behind a cell the map has
// observed occupied is not; the prediction follows the mount link's pose as the crane moves; and
// an unknown mount link is an error naming the scanner.

#include "craneguard/sim/scanner_views.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

MountedLidar TipLidar() {
  MountedLidar l;
  l.name = "tip_lidar";
  l.link = "extension";
  l.X_LS.translation() = Eigen::Vector3d(1.4, 0, 0.2);
  l.lidar.elevation_min = -45 * M_PI / 180;
  l.lidar.elevation_max = 45 * M_PI / 180;
  l.lidar.beams = 31;  // rows 3° apart: 0°, ±3°, … ±45°
  l.lidar.max_range = 20;
  return l;
}

struct Fixture {
  RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  KinematicsData kin{crane};
  Eigen::Isometry3d LidarPose() {
    EXPECT_EQ(ComputeForwardKinematics(crane, q, &kin), KinematicsStatus::kOk);
    return kin.X_WL[static_cast<std::size_t>(crane.FindLink("extension"))] * TipLidar().X_LS;
  }
};

// A point at `range` from the lidar in its own frame at elevation `elevation_deg`, azimuth 30°.
Eigen::Vector3d InLidarFrame(const Eigen::Isometry3d& X_WS, double range, double elevation_deg) {
  const double e = elevation_deg * M_PI / 180, a = 30 * M_PI / 180;
  return X_WS * Eigen::Vector3d(range * std::cos(e) * std::cos(a), range * std::cos(e) * std::sin(a), range * std::sin(e));
}

TEST(ScannerViews, APointInTheFieldIsSeenOneAboveItBeyondItsRangeOrBehindAnOccupiedCellIsNot) {
  Fixture f;
  const Eigen::Isometry3d X_WS = f.LidarPose();
  const ScannerViews views(f.crane, {TipLidar()});
  const Aabb area{Eigen::Vector3d(-8, -8, -2), Eigen::Vector3d(8, 8, 6)};
  ObservedSpace space(area, 0.1);
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 9)}, space), 1);
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, -39)}, space), 1);
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 9.8)}, space), 1) << "4 cm beside a row: within half a cell";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 10.5)}, space), 0) << "between two rows, 8 cm from each";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 0.9, 10.5)}, space), 1) << "the same angle nearer: 2.4 cm from a row";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 60)}, space), 0) << "above the field";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, -70)}, space), 0) << "below the field";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 25.0, 0)}, space), 0) << "beyond the range";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 0.3, 0)}, space), 0) << "nearer than min_range";
  // An occupied cell on the line, 1.5 m out: the point 3 m out behind it is shaded, one beside it is not.
  const Eigen::Vector3d blocker = InLidarFrame(X_WS, 1.5, 9);
  Scan hit;
  hit.origins_W.push_back(blocker + Eigen::Vector3d(0, 0, 2));
  hit.points.points = blocker.cast<float>();
  hit.line.push_back(0);
  for (int i = 0; i < 5; ++i) space.Insert(hit, 100, 0);
  ASSERT_EQ(space.StateAt(blocker), ObservedState::kOccupied);
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 9)}, space), 0) << "behind the occupied cell";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 24)}, space), 1) << "beside it";
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 9), InLidarFrame(X_WS, 3.0, 24), InLidarFrame(X_WS, 3.0, 80)}, space), 1);
}

TEST(ScannerViews, ThePredictionFollowsTheMountLinkAsTheCraneMoves) {
  Fixture f;
  MountedLidar short_range = TipLidar();
  short_range.lidar.max_range = 4;
  const ScannerViews views(f.crane, {short_range});
  ObservedSpace space(Aabb{Eigen::Vector3d(-8, -8, -2), Eigen::Vector3d(8, 8, 6)}, 0.1);
  const Eigen::Vector3d p = InLidarFrame(f.LidarPose(), 3.0, 0);
  ASSERT_EQ(views.Seen(f.q, {p}, space), 1);
  // Slewed half a turn, the lidar stands across the column, more than its 4 m from the point.
  f.q[0] = M_PI;
  const Eigen::Isometry3d X_WS = f.LidarPose();
  ASSERT_GT((X_WS.translation() - p).norm(), 4.0);
  EXPECT_EQ(views.Seen(f.q, {p}, space), 0);
  EXPECT_EQ(views.Seen(f.q, {InLidarFrame(X_WS, 3.0, 0)}, space), 1);
}

TEST(ScannerViews, AScannerOnALinkTheCraneDoesNotHaveIsAnErrorNamingIt) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  MountedLidar l = TipLidar();
  l.link = "mast";
  try {
    ScannerViews views(crane, {l});
    FAIL() << "no error";
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("tip_lidar"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("mast"));
  }
}

}  // namespace
}  // namespace craneguard
