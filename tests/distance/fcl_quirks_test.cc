// What FCL 0.7 (Debian 12) does that craneguard works around. Each test pins one behaviour, so a
// future FCL that changes it fails here and the workaround (plugins/fcl/fcl_backend.cc) can go.

#include <cstdio>
#include <memory>
#include <random>

#include <fcl/fcl.h>
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/triangle_mesh.h"
#include "craneguard/io/mesh_io.h"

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

namespace craneguard {
namespace {

// The occupied leaves of a map as one mesh of boxes: the exact geometry fcl::OcTree stands for.
TriangleMesh VoxelBoxes(const octomap::OcTree& tree) {
  TriangleMesh boxes;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() << it.getX(), it.getY(), it.getZ();
    boxes.Append(MakeBoxMesh(Eigen::Vector3d::Constant(it.getSize())), X);
  }
  return boxes;
}

// Reported as "FCL's mesh-vs-OcTree distance is off by a few centimetres". Measured here, FCL
// is exact for the voxels it is given; the centimetres are the voxelisation: against the true
// scene surface the map's distance is short by up to a voxel's half-diagonal (plus scan noise).
TEST(FclQuirks, MeshVsOcTreeDistanceIsExactForTheVoxelsButNotTheSurface) {
  const Scene scene = LoadScene(std::string(CRANEGUARD_SOURCE_DIR) + "/models/scenes/paper.yaml");
  EnvironmentOptions options;
  options.processing = scene.processing;
  const EnvironmentModel env = BuildEnvironment(SimulateScan(scene.CombinedMesh(), scene.scanner), options, nullptr);
  const TriangleMesh grabber = LoadMesh(std::string(CRANEGUARD_SOURCE_DIR) + "/models/hiab_xs033/meshes/grabber.stl");
  auto grabber_model = Model(grabber);
  fcl::CollisionObjectd a(grabber_model, fcl::Transform3d::Identity());
  fcl::CollisionObjectd octree(std::make_shared<fcl::OcTreed>(env.octree), fcl::Transform3d::Identity());
  fcl::CollisionObjectd boxes(Model(VoxelBoxes(*env.octree)), fcl::Transform3d::Identity());
  fcl::CollisionObjectd truth(Model(scene.CombinedMesh()), fcl::Transform3d::Identity());
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst_vs_voxels = 0.0, worst_vs_surface = 0.0;
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    fcl::Transform3d X = fcl::Transform3d::Identity();
    X.linear() = Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    X.translation() << 2.2 + 2.2 * u(rng), -1.0 + 2.4 * u(rng), 1.2 + 1.2 * u(rng);
    a.setTransform(X);
    a.computeAABB();
    fcl::DistanceRequestd request(true);
    fcl::DistanceResultd r_octree, r_boxes, r_truth;
    fcl::distance(&a, &octree, request, r_octree);
    fcl::distance(&a, &boxes, request, r_boxes);
    fcl::distance(&a, &truth, request, r_truth);
    if (r_boxes.min_distance <= 0 || r_boxes.min_distance > 0.5) continue;
    ++compared;
    worst_vs_voxels = std::max(worst_vs_voxels, std::abs(r_octree.min_distance - r_boxes.min_distance));
    worst_vs_surface = std::max(worst_vs_surface, r_truth.min_distance - r_octree.min_distance);
  }
  ASSERT_GT(compared, 10);
  std::printf("fcl::OcTree vs exact voxel boxes: worst %.2e m; vs the true surface: worst %.4f m (%d poses)\n",
              worst_vs_voxels, worst_vs_surface, compared);
  EXPECT_LT(worst_vs_voxels, 1e-6);
  const double half_diagonal = 0.5 * std::sqrt(3.0) * env.octree->getResolution();
  EXPECT_GT(worst_vs_surface, 0.01) << "the map's distance is short of the surface by up to a voxel";
  EXPECT_LT(worst_vs_surface, 2 * half_diagonal + 0.02);
}

}  // namespace
}  // namespace craneguard
