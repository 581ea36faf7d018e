// 3DTK and OctoMap scan-graph files, against transforms computed here independently, and the
// double-precision path that keeps georeferenced coordinates exact.

#include "craneguard/io/scan_formats.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <octomap/math/Pose6D.h>

#include "craneguard/common/error.h"
#include "craneguard/io/cloud_io.h"
#include "error_of.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

using test::ErrorOf;

TEST(Read3dtkScan, AppliesThePoseTheHandednessAndCentimetres) {
  const std::string dir = test::TempDir("3dtk");
  // 3DTK: x right, y up, z forward (left-handed), cm. A point 1 m ahead and 2 m up.
  std::ofstream(dir + "/scan000.3d") << "1234 x 567\n0 200 100\n-50 0 0 77\n30.5 -10 400.25\n";
  std::ofstream(dir + "/scan000.pose") << "100 20 -300\n10 -20 30\n";
  CloudReadReport report;
  const PointCloud cloud = ReadPointCloud(dir + "/scan000.3d", &report);
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_THAT(report.format, HasSubstr("scan000.pose"));
  // Independently: 3DTK's EulerToMatrix4 (column-major OpenGL matrix), written out entry by entry.
  const double d = M_PI / 180, sx = std::sin(10 * d), cx = std::cos(10 * d), sy = std::sin(-20 * d), cy = std::cos(-20 * d),
               sz = std::sin(30 * d), cz = std::cos(30 * d);
  const double m[16] = {cy * cz, sx * sy * cz + cx * sz, -cx * sy * cz + sx * sz, 0, -cy * sz, -sx * sy * sz + cx * cz,
                        cx * sy * sz + sx * cz, 0, sy, -sx * cy, cx * cy, 0, 100, 20, -300, 1};
  const double in[3][3] = {{0, 200, 100}, {-50, 0, 0}, {30.5, -10, 400.25}};
  for (int k = 0; k < 3; ++k) {
    double g[3];
    for (int r = 0; r < 3; ++r) g[r] = m[r] * in[k][0] + m[4 + r] * in[k][1] + m[8 + r] * in[k][2] + m[12 + r];
    // 3DTK → right-handed z up, cm → m: (z, −x, y) / 100.
    const Eigen::Vector3d want(g[2] / 100, -g[0] / 100, g[1] / 100);
    EXPECT_LT((cloud.PointInW(k) - want).norm(), 1e-6) << k << ": " << cloud.PointInW(k).transpose() << " vs " << want.transpose();
  }
  // Without the pose, and in meters by option: the point 1 m ahead, 2 m up is (1, 0, 2) m·100.
  std::remove((dir + "/scan000.pose").c_str());
  CloudReadOptions meters;
  meters.unit_m = 1.0;
  const PointCloud plain = ReadPointCloud(dir + "/scan000.3d", &report, meters);
  EXPECT_LT((plain.PointInW(0) - Eigen::Vector3d(100, 0, 200)).norm(), 1e-9);
  EXPECT_THAT(report.format, HasSubstr("identity"));
}

TEST(Read3dtkScan, BadLinesNameTheFileAndLine) {
  const std::string dir = test::TempDir("3dtk_bad");
  std::ofstream(dir + "/scan001.3d") << "0 0 0\n1 2 oops\n";
  EXPECT_THAT(ErrorOf([&] { ReadPointCloud(dir + "/scan001.3d"); }), AllOf(HasSubstr("scan001.3d:2"), HasSubstr("x y z")));
  std::ofstream(dir + "/scan002.3d") << "0 0 0\n";
  std::ofstream(dir + "/scan002.pose") << "1 2 3\n";
  EXPECT_THAT(ErrorOf([&] { ReadPointCloud(dir + "/scan002.3d"); }), AllOf(HasSubstr("scan002.pose"), HasSubstr("two lines")));
}

TEST(ReadOctoMapScanGraph, EveryScanIsPlacedByItsNodePoseAsOctomapDoes) {
  const std::string dir = test::TempDir("scan_graph");
  std::ofstream(dir + "/scan.dat") << "# two scans\nNODE 1 2 0.5 0.1 -0.2 1.3\n1 0 0\n0 2 0.25\nNODE -3 0 1 0 0 3.14159\n"
                                      "2 0.5 -0.5\n";
  CloudReadReport report;
  const PointCloud cloud = ReadPointCloud(dir + "/scan.dat", &report);
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_THAT(report.format, HasSubstr("2 scans"));
  // OctoMap's own pose arithmetic is the reference.
  const octomath::Pose6D a(1, 2, 0.5, 0.1, -0.2, 1.3), b(-3, 0, 1, 0, 0, 3.14159);
  const octomath::Vector3 want[3] = {a.transform({1, 0, 0}), a.transform({0, 2, 0.25}), b.transform({2, 0.5, -0.5})};
  for (int k = 0; k < 3; ++k)
    EXPECT_LT((cloud.PointInW(k) - Eigen::Vector3d(want[k].x(), want[k].y(), want[k].z())).norm(), 1e-5) << k;
  // Units: the same file in millimetres.
  CloudReadOptions mm;
  mm.unit_m = 0.001;
  EXPECT_NEAR(ReadPointCloud(dir + "/scan.dat", nullptr, mm).PointInW(0).x(), 0.001 * cloud.PointInW(0).x(), 1e-9);
  std::ofstream(dir + "/orphan.dat") << "1 2 3\n";
  EXPECT_THAT(ErrorOf([&] { ReadPointCloud(dir + "/orphan.dat"); }), AllOf(HasSubstr("orphan.dat:1"), HasSubstr("NODE")));
  std::ofstream(dir + "/badnode.dat") << "NODE 1 2 3\n";
  EXPECT_THAT(ErrorOf([&] { ReadPointCloud(dir + "/badnode.dat"); }), AllOf(HasSubstr("badnode.dat:1"), HasSubstr("roll pitch yaw")));
}

TEST(ReadPointCloud, GeoreferencedCoordinatesKeepTheirMillimetres) {
  const std::string dir = test::TempDir("utm_read");
  // UTM zone 32 easting/northing with 0.1 mm digits: float alone would keep only ~0.5 m here.
  const double e0 = 512345.6789, n0 = 6712345.4321;
  std::ofstream out(dir + "/utm.xyz");
  out.precision(12);
  for (int i = 0; i < 50; ++i) out << e0 + 0.0137 * i << " " << n0 - 0.0071 * i << " " << 101.2345 + 0.0003 * i << "\n";
  out.close();
  const PointCloud cloud = ReadPointCloud(dir + "/utm.xyz");
  ASSERT_EQ(cloud.size(), 50u);
  EXPECT_TRUE(cloud.has_local_origin());
  double worst = 0, naive = 0;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d want(e0 + 0.0137 * i, n0 - 0.0071 * i, 101.2345 + 0.0003 * i);
    worst = std::max(worst, (cloud.PointInW(i) - want).norm());
    naive = std::max(naive, (want.cast<float>().cast<double>() - want).norm());
  }
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(naive, 0.01) << "the test data must be beyond float's reach, or this test proves nothing";
  // Written out (in W, doubles) and read back: still to the 0.1 mm.
  WritePly(dir + "/utm.ply", cloud);
  const PointCloud back = ReadPointCloud(dir + "/utm.ply");
  ASSERT_EQ(back.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_LT((back.PointInW(i) - cloud.PointInW(i)).norm(), 1e-6);
  // Small coordinates stay as they were: no origin.
  std::ofstream(dir + "/near.xyz") << "1 2 3\n-999 0 5\n";
  EXPECT_FALSE(ReadPointCloud(dir + "/near.xyz").has_local_origin());
}

}  // namespace
}  // namespace craneguard
