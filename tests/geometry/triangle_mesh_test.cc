#include "craneguard/geometry/triangle_mesh.h"

#include <map>

#include <gtest/gtest.h>

namespace craneguard {
namespace {

double SignedVolume(const TriangleMesh& m) {
  double v = 0;
  for (Eigen::Index t = 0; t < m.triangles.cols(); ++t) {
    const Eigen::Vector3d a = m.vertices.col(m.triangles(0, t)), b = m.vertices.col(m.triangles(1, t)),
                          c = m.vertices.col(m.triangles(2, t));
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

// Closed and consistently oriented: every directed edge appears once and its reverse once.
bool IsClosedAndOriented(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index t = 0; t < m.triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k) ++directed[{m.triangles(k, t), m.triangles((k + 1) % 3, t)}];
  for (const auto& [e, n] : directed)
    if (n != 1 || directed.count({e.second, e.first}) == 0) return false;
  return true;
}

TEST(PrimitiveMeshes, AreClosedOutwardAndHaveTheirVolume) {
  const TriangleMesh box = MakeBoxMesh({1.0, 2.0, 3.0});
  EXPECT_TRUE(IsClosedAndOriented(box));
  EXPECT_NEAR(SignedVolume(box), 6.0, 1e-12);
  EXPECT_NEAR(box.Area(), 2 * (2 + 3 + 6), 1e-12);

  const TriangleMesh cyl = MakeCylinderMesh(0.5, 2.0, 64);
  EXPECT_TRUE(IsClosedAndOriented(cyl));
  EXPECT_NEAR(SignedVolume(cyl), M_PI * 0.25 * 2.0, 0.01);

  const TriangleMesh sphere = MakeSphereMesh(1.0, 3);
  EXPECT_TRUE(IsClosedAndOriented(sphere));
  EXPECT_NEAR(SignedVolume(sphere), 4.0 / 3.0 * M_PI, 0.05);
}

TEST(TriangleMesh, AppendMapsVerticesAndOffsetsIndices) {
  TriangleMesh m = MakeBoxMesh({1, 1, 1});
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << 10, 0, 0;
  m.Append(MakeBoxMesh({1, 1, 1}), X);
  EXPECT_EQ(m.num_triangles(), 24u);
  EXPECT_EQ(m.num_vertices(), 16u);
  EXPECT_NEAR(m.BoundsMax().x(), 10.5, 1e-12);
  EXPECT_EQ(m.triangles.rightCols(12).minCoeff(), 8);
  EXPECT_NEAR(SignedVolume(m), 2.0, 1e-12);
}

}  // namespace
}  // namespace craneguard
