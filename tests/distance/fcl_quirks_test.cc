// What FCL 0.7 (Debian 12) does that craneguard works around. Each test pins one behaviour, so a
// future FCL that changes it fails here and the workaround (plugins/fcl/fcl_backend.cc) can go.

#include <memory>

#include <fcl/fcl.h>
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {
namespace {

std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> Model(const TriangleMesh& mesh) {
  auto m = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v;
  std::vector<fcl::Triangle> t;
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i) v.push_back(mesh.vertices.col(i));
  for (Eigen::Index i = 0; i < mesh.triangles.cols(); ++i)
    t.emplace_back(mesh.triangles(0, i), mesh.triangles(1, i), mesh.triangles(2, i));
  m->beginModel();
  m->addSubModel(v, t);
  m->endModel();
  return m;
}

// One occupied 0.1 m voxel: the cell [1.0, 1.1) × [0, 0.1) × [0, 0.1).
std::shared_ptr<octomap::OcTree> OneVoxel() {
  auto tree = std::make_shared<octomap::OcTree>(0.1);
  tree->updateNode(1.05, 0.05, 0.05, true);
  tree->updateInnerOccupancy();
  return tree;
}

TEST(FclQuirks, MeshVsOcTreeNearestPointsComeInOctreeFirstOrder) {
  auto box = Model(MakeBoxMesh({0.2, 0.2, 0.2}));
  fcl::CollisionObjectd mesh(box, fcl::Transform3d::Identity());
  fcl::CollisionObjectd tree(std::make_shared<fcl::OcTreed>(OneVoxel()), fcl::Transform3d::Identity());
  fcl::DistanceRequestd request(true);
  fcl::DistanceResultd result;
  fcl::distance(&mesh, &tree, request, result);
  EXPECT_NEAR(result.min_distance, 0.9, 1e-9);
  // Asked (mesh, octree), FCL answers (octree point, mesh point).
  EXPECT_NEAR(result.nearest_points[0].x(), 1.0, 1e-9) << "FCL fixed the order: drop the swap in fcl_backend.cc";
  EXPECT_NEAR(result.nearest_points[1].x(), 0.1, 1e-9);
}

TEST(FclQuirks, BackendReturnsNearestPointsInObjectOrder) {
  BackendConfig config;
  config.backend = "fcl";
  auto fcl = CreateBackend(config);
  ObjectGeometry box{"box", {}, std::make_shared<TriangleMesh>(MakeBoxMesh({0.2, 0.2, 0.2})), nullptr};
  ObjectGeometry voxel{"voxel", {}, nullptr, OneVoxel()};
  fcl->AddObject(box);
  fcl->AddObject(voxel);
  fcl->AddPair(0, 1);
  fcl->AddPair(1, 0);
  PairResult r;
  fcl->ComputeDistance(0, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), 1.0, &r);
  ASSERT_EQ(r.status, DistanceStatus::kWithinMargin);
  EXPECT_NEAR(r.distance, 0.9, 1e-9);
  EXPECT_NEAR(r.p_WCa.x(), 0.1, 1e-9);  // on the box
  EXPECT_NEAR(r.p_WCb.x(), 1.0, 1e-9);  // on the voxel
  EXPECT_NEAR(r.nhat_BA_W.x(), -1.0, 1e-9);
  fcl->ComputeDistance(1, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), 1.0, &r);
  EXPECT_NEAR(r.p_WCa.x(), 1.0, 1e-9);  // on the voxel, now object A
  EXPECT_NEAR(r.p_WCb.x(), 0.1, 1e-9);
}

// Builds a 100-point BVH_MODEL_POINTCLOUD and asks its distance to a box.
void DistanceToPointCloudModel() {
  auto cloud = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v;
  for (int i = 0; i < 100; ++i) v.emplace_back(1.0 + 0.001 * i, 0.2, 0.0);
  cloud->beginModel();
  cloud->addSubModel(v);
  cloud->endModel();
  auto box = Model(MakeBoxMesh({0.2, 0.2, 0.2}));
  fcl::CollisionObjectd a(box, fcl::Transform3d::Identity());
  fcl::CollisionObjectd b(cloud, fcl::Transform3d::Identity());
  fcl::DistanceRequestd request(true);
  fcl::DistanceResultd result;
  fcl::distance(&a, &b, request, result);
  std::fprintf(stderr, "survived with distance %f\n", result.min_distance);
  std::exit(0);
}

TEST(FclQuirksDeathTest, PointCloudBvhModelsCrashInDistanceQueries) {
  // Why point mode uses degenerate triangles instead of BVH_MODEL_POINTCLOUD. If this starts
  // passing through ("survived"), FCL fixed it.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(DistanceToPointCloudModel(), "");
}

TEST(FclQuirks, DegenerateTrianglesGiveExactPointDistances) {
  auto points = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v = {{1.0, 0.2, 0.0}, {1.5, 0.0, 0.0}};
  std::vector<fcl::Triangle> t = {{0, 0, 0}, {1, 1, 1}};
  points->beginModel();
  points->addSubModel(v, t);
  points->endModel();
  auto box = Model(MakeBoxMesh({0.2, 0.2, 0.2}));
  fcl::CollisionObjectd a(box, fcl::Transform3d::Identity()), b(points, fcl::Transform3d::Identity());
  fcl::DistanceRequestd request(true);
  fcl::DistanceResultd result;
  fcl::distance(&a, &b, request, result);
  EXPECT_NEAR(result.min_distance, std::hypot(0.9, 0.1), 1e-12);
}

}  // namespace
}  // namespace craneguard
