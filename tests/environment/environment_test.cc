#include "craneguard/environment/environment.h"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/environment/unknown_space.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"
#include "error_of.h"
#include "test_paths.h"
#include "wall_scan.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string PaperScene() { return test::SourcePath("models/scenes/paper.yaml"); }

std::size_t CountIn(const PointCloud& cloud, const Aabb& box) {
  const auto keep = InsideBox(cloud, box);
  return static_cast<std::size_t>(std::count(keep.begin(), keep.end(), true));
}

class PaperSceneTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new Scene(LoadScene(PaperScene()));
    scan_ = new Scan(SimulateScan(scene_->CombinedMesh(), scene_->scanner));
    EnvironmentOptions options;
    options.processing = scene_->processing;
    // The scan's own properties (the paper's Fig. 3): unknown space not filled in.
    options.processing.unknown_space = UnknownSpace::kOff;
    env_ = new EnvironmentModel(BuildEnvironment(*scan_, options, nullptr, &report_));
  }
  static void TearDownTestSuite() {
    delete env_;
    delete scan_;
    delete scene_;
  }
  static Scene* scene_;
  static Scan* scan_;
  static EnvironmentModel* env_;
  static EnvironmentReport report_;
};
Scene* PaperSceneTest::scene_ = nullptr;
Scan* PaperSceneTest::scan_ = nullptr;
EnvironmentModel* PaperSceneTest::env_ = nullptr;
EnvironmentReport PaperSceneTest::report_;

// The paper's ~5500 points are its working area's; the bundled scene maps every link's reach
// (the mapped volume), so the paper's box is counted on its own.
TEST_F(PaperSceneTest, GivesAboutThePapersPointCountWithMinimumSpacing) {
  const Aabb papers_area{Eigen::Vector3d(2.0, -1.6, -0.04), Eigen::Vector3d(4.6, 1.2, 2.2)};
  ASSERT_TRUE(scene_->processing.working_area.Contains(papers_area.min) && scene_->processing.working_area.Contains(papers_area.max));
  std::size_t in_papers_area = 0;
  for (Eigen::Index i = 0; i + static_cast<Eigen::Index>(env_->unknown.shadow_cells) < env_->cloud.points.cols(); ++i)
    in_papers_area += papers_area.Contains(env_->cloud.PointInW(i));
  EXPECT_GE(in_papers_area, 5000u);
  EXPECT_LE(in_papers_area, 6000u);
  EXPECT_GT(report_.raw_points, env_->cloud.size());
  // No two points closer than 3 cm: every pair.
  const auto& p = env_->cloud.points;
  for (Eigen::Index i = 0; i + 1 < p.cols(); ++i)
    ASSERT_GE((p.colwise() - p.col(i)).colwise().squaredNorm().array().segment(i + 1, p.cols() - i - 1).minCoeff(), 0.03f * 0.03f - 1e-7f)
        << i;
}

TEST_F(PaperSceneTest, LeavesAShadowBehindTheObstacle) {
  // The obstacle spans x 2.8..3.8, y -0.5..0.5; the scanner stands at (5.6, 2.6), 2.4 m up.
  // Behind the obstacle as seen from there (towards -x, -y), nothing can be seen.
  EXPECT_EQ(CountIn(env_->cloud, {Eigen::Vector3d(2.0, -1.5, -0.05), Eigen::Vector3d(2.6, -0.8, 0.05)}), 0u);
  EXPECT_EQ(CountIn(env_->cloud, {Eigen::Vector3d(2.9, -0.6, 0.05), Eigen::Vector3d(3.7, -0.49, 1.45)}), 0u)
      << "the far (-y) face must be unseen";
  EXPECT_EQ(CountIn(env_->cloud, {Eigen::Vector3d(2.7, -0.4, 0.05), Eigen::Vector3d(2.81, 0.4, 1.45)}), 0u)
      << "the far (-x) face must be unseen";
  EXPECT_GT(CountIn(env_->cloud, {Eigen::Vector3d(2.9, 0.45, 0.1), Eigen::Vector3d(3.7, 0.55, 1.4)}), 300u) << "near face";
}

TEST_F(PaperSceneTest, TheDefaultShadowModeCoversTheUnseenFaces) {
  EnvironmentOptions options;
  options.processing = scene_->processing;
  ASSERT_EQ(options.processing.unknown_space, UnknownSpace::kShadow) << "the shadow mode is the default";
  const EnvironmentModel shadowed = BuildEnvironment(*scan_, options, nullptr, nullptr);
  EXPECT_GT(shadowed.cloud.size(), env_->cloud.size());
  EXPECT_GT(CountIn(shadowed.cloud, {Eigen::Vector3d(2.9, -0.6, 0.05), Eigen::Vector3d(3.7, -0.40, 1.45)}), 0u)
      << "the far (-y) face is covered by shadow cells";
  EXPECT_GT(CountIn(shadowed.cloud, {Eigen::Vector3d(2.7, -0.4, 0.05), Eigen::Vector3d(2.9, 0.4, 1.45)}), 0u)
      << "the far (-x) face is covered by shadow cells";
}

TEST_F(PaperSceneTest, RawScanIsDenserNearTheScanner) {
  // Two 0.4 m floor patches on one bearing from the scanner (-105°, clear of the obstacle), at
  // 2.4 m and 5 m: points per m² fall with range.
  const std::size_t near = CountIn(scan_->points, {Eigen::Vector3d(4.78, 0.08, -0.05), Eigen::Vector3d(5.18, 0.48, 0.05)});
  const std::size_t far = CountIn(scan_->points, {Eigen::Vector3d(4.11, -2.43, -0.05), Eigen::Vector3d(4.51, -2.03, 0.05)});
  EXPECT_GT(far, 0u);
  EXPECT_GT(near, 2 * far);
  // The seen face of the obstacle (≈2.5 m away) is denser than that far floor too.
  const std::size_t near_face = CountIn(scan_->points, {Eigen::Vector3d(2.9, 0.45, 0.1), Eigen::Vector3d(3.7, 0.55, 1.4)});
  EXPECT_GT(near_face / (0.8 * 1.3), 2.0 * far / (0.4 * 0.4));
}

TEST_F(PaperSceneTest, ScannerGeometryMatchesThePaper) {
  // 0.25° beams over 190°, 0.2° between lines at 5°/s and 25 Hz.
  EXPECT_NEAR(scene_->scanner.tilt_step() * 180 / M_PI, 0.2, 1e-12);
  const std::size_t beams = 761;
  EXPECT_EQ(scan_->rays, beams * scan_->origins_W.size());
  for (std::size_t l = 1; l < scan_->encoder_angle.size(); ++l)
    ASSERT_NEAR(scan_->encoder_angle[l] - scan_->encoder_angle[l - 1], 0.2 * M_PI / 180, 1e-12);
  // Every point carries the origin it was seen from, within the sensor's range of it.
  for (std::size_t i = 0; i < scan_->line.size(); i += 97) {
    const double r = (scan_->points.points.col(static_cast<Eigen::Index>(i)).cast<double>() -
                      scan_->origins_W[static_cast<std::size_t>(scan_->line[i])]).norm();
    ASSERT_GE(r, scene_->scanner.min_range - 1e-3);
    ASSERT_LE(r, scene_->scanner.max_range);
  }
}

TEST_F(PaperSceneTest, OctoMapCarvesFreeSpaceAndLeavesTheShadowUnknown) {
  ASSERT_TRUE(env_->octree);
  const octomap::OcTree& tree = *env_->octree;
  EXPECT_EQ(CellAt(tree, {3.3, 0.52, 0.75}), CellState::kOccupied);  // the seen face
  EXPECT_EQ(CellAt(tree, {4.3, 0.9, 1.0}), CellState::kFree);         // between scanner and obstacle
  EXPECT_EQ(CellAt(tree, {3.3, 0.0, 0.75}), CellState::kUnknown);     // inside the obstacle
  EXPECT_EQ(CellAt(tree, {2.3, -1.15, 0.3}), CellState::kUnknown);    // in its shadow
  // The round trip through .bt keeps every cell's state.
  const std::string dir = test::TempDir("octomap_round_trip");
  for (const char* name : {"/m.bt", "/m.ot"}) {
    SaveOctoMap(tree, dir + name);
    const auto back = LoadOctoMap(dir + name);
    EXPECT_EQ(back->getResolution(), tree.getResolution());
    EXPECT_EQ(back->getNumLeafNodes(), tree.getNumLeafNodes());
    for (const Eigen::Vector3d p : {Eigen::Vector3d(3.3, 0.52, 0.75), Eigen::Vector3d(4.3, 0.9, 1.0), Eigen::Vector3d(2.3, -1.15, 0.3)})
      EXPECT_EQ(CellAt(*back, p), CellAt(tree, p)) << name;
  }
}

TEST_F(PaperSceneTest, ConservativeUnknownFillsTheShadow) {
  EnvironmentOptions options;
  options.processing = scene_->processing;
  const PointCloud plain = OccupiedVoxelCentres(*env_->octree, options.processing.working_area, false);
  const PointCloud cautious = OccupiedVoxelCentres(*env_->octree, options.processing.working_area, true);
  // Unseen space is bounded by the frontier of the carved free space: the surface of the
  // shadow volume behind the obstacle, which the plain map leaves open.
  const Aabb shadow{Eigen::Vector3d(2.0, -1.5, -0.05), Eigen::Vector3d(2.6, -0.8, 1.6)};
  EXPECT_EQ(CountIn(plain, shadow), 0u);
  EXPECT_GT(CountIn(cautious, shadow), 50u);
  EXPECT_GT(cautious.size(), plain.size());
}

TEST(SelfFilter, RemovesEveryReturnFromTheCraneInView) {
  const Scene scene = LoadScene(PaperScene());
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  Eigen::VectorXd q(6);
  q << 0.3, 0.9, -1.9, 0.6, 0, 0;  // booms and grabber over the working area
  SetPlumbPassiveAngles(crane, &q);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q, &kin);
  TriangleMesh world = scene.CombinedMesh();
  std::vector<float> xyz;
  for (const auto& c : SampleRobot(crane, {})) {
    world.Append(crane.link(c.link).collision_mesh, kin.X_WL[static_cast<std::size_t>(c.link)]);
    const Eigen::Matrix3Xf p = (kin.X_WL[static_cast<std::size_t>(c.link)] * c.surface.cloud.points.cast<double>()).cast<float>();
    xyz.insert(xyz.end(), p.data(), p.data() + p.size());
  }
  PointCloud crane_W;
  crane_W.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  const Scan scan = SimulateScan(world, scene.scanner);
  EnvironmentOptions options;
  options.processing = scene.processing;
  options.processing.min_spacing = 0;  // keep every return: check each one
  options.processing.unknown_space = UnknownSpace::kOff;  // returns only: shadow cells are no returns
  const EnvironmentModel unfiltered = BuildEnvironment(scan, options, nullptr);
  const EnvironmentModel filtered = BuildEnvironment(scan, options, &crane_W);
  auto near_crane = [&](const PointCloud& cloud) {
    const auto far = FartherThan(cloud, crane_W, options.processing.self_filter_radius);
    return static_cast<std::size_t>(std::count(far.begin(), far.end(), false));
  };
  EXPECT_GT(near_crane(unfiltered.cloud), 500u) << "the crane must be in view for this test";
  EXPECT_EQ(near_crane(filtered.cloud), 0u);
  EXPECT_EQ(CellAt(*filtered.octree, kin.X_WL[static_cast<std::size_t>(crane.FindLink("jib"))].translation()) == CellState::kOccupied, false);
}

TEST(BuildEnvironment, TheIsolatedReturnFilterRemovesSpuriousEchoesFromCloudAndMapButNoSurface) {
  // A wall 6 m in front of the scanner; 5 % of the beams echo at a random range short of it.
  const test::WallAhead scene = test::WallAheadOfTheScanner();
  const TriangleMesh& wall = scene.wall;
  ScannerConfig s = scene.scanner;
  s.outlier_probability = 0.05;
  const Scan scan = SimulateScan(wall, s);
  EnvironmentOptions options;
  options.processing.min_spacing = 0;  // keep every return: check each one
  options.processing.unknown_space = UnknownSpace::kOff;
  options.build_octomap = true;
  // An echo within the filter's radius of the wall has wall points for neighbours and stays
  // (it is next to a real surface); one farther out is alone, unless it is within a metre or two
  // of the scanner, where neighbouring beams are millimetres apart and their echoes clump (a
  // fixed radius cannot tell those from a surface; docs say so).
  auto count = [](const PointCloud& c, bool in_free_air) {
    std::size_t n = 0;
    for (Eigen::Index i = 0; i < c.points.cols(); ++i)
      n += in_free_air ? c.points(0, i) < 5.8 && c.points.col(i).norm() > 2.0f : c.points(0, i) > 5.99;
    return n;
  };
  EnvironmentReport plain_report, filtered_report;
  const EnvironmentModel plain = BuildEnvironment(scan, options, nullptr, &plain_report);
  options.processing.outlier_radius = 0.15;
  const EnvironmentModel filtered = BuildEnvironment(scan, options, nullptr, &filtered_report);
  const std::size_t echoes = count(plain.cloud, true);
  ASSERT_GT(echoes, 50u) << "the scan must hold spurious echoes for this test";
  EXPECT_LE(count(filtered.cloud, true), echoes / 50) << "spurious echoes left in free air";
  EXPECT_EQ(count(filtered.cloud, false), count(plain.cloud, false)) << "a wall point was removed";
  EXPECT_EQ(filtered_report.outliers, plain.cloud.size() - filtered.cloud.size());
  EXPECT_GE(filtered_report.outliers, count(plain.cloud, true));
  EXPECT_EQ(plain_report.outliers, 0u);
  // The map: no occupied cell in front of the wall once the echoes are gone.
  std::size_t occupied_in_front = 0;
  for (auto it = filtered.octree->begin_leafs(); it != filtered.octree->end_leafs(); ++it)
    occupied_in_front += filtered.octree->isNodeOccupied(*it) && it.getX() < 5.8;
  std::size_t plain_in_front = 0;
  for (auto it = plain.octree->begin_leafs(); it != plain.octree->end_leafs(); ++it)
    plain_in_front += plain.octree->isNodeOccupied(*it) && it.getX() < 5.8;
  EXPECT_GT(plain_in_front, 20u);
  EXPECT_LE(occupied_in_front, plain_in_front / 100);
}

TEST(LoadScene, TheIsolatedReturnFilterKeysAreCheckedAndNamed) {
  const std::string dir = test::TempDir("outlier_keys");
  auto error_of = [&](const std::string& processing) {
    std::ofstream(dir + "/s.yaml") << "scene:\n  objects:\n    - {name: b, type: box, size: [1, 1, 1], pose: {xyz: [3, 0, 0]}}\n"
                                      "  processing: {" << processing << "}\n";
    return test::ErrorOf([&] { LoadScene(dir + "/s.yaml"); });
  };
  EXPECT_EQ(error_of("outlier_radius: 0.2, outlier_min_neighbours: 3"), "no error");
  EXPECT_THAT(error_of("outlier_radius: -0.1"), AllOf(HasSubstr("s.yaml"), HasSubstr("outlier_radius")));
  EXPECT_THAT(error_of("outlier_radius: 5"), AllOf(HasSubstr("s.yaml"), HasSubstr("outlier_radius")));
  EXPECT_THAT(error_of("outlier_min_neighbours: 0"), AllOf(HasSubstr("s.yaml"), HasSubstr("outlier_min_neighbours")));
  EXPECT_THAT(error_of("outlier_min_neighbours: 2.5"), AllOf(HasSubstr("s.yaml"), HasSubstr("outlier_min_neighbours")));
}

TEST(SimpleScene, FreeOccupiedAndUnknownWhereExpected) {
  // A wall 5 m in front of a level scanner: free up to it, occupied at it, unknown behind.
  const std::string dir = test::TempDir("simple_scene");
  std::ofstream(dir + "/wall.yaml") << R"(scene:
  objects:
    - {name: wall, type: box, size: [0.2, 6.0, 4.0], pose: {xyz: [5.1, 0, 0]}}
  scanner:
    pose: {xyz: [0, 0, 0]}
    tilt_start_deg: -20
    tilt_end_deg: 20
    range_noise_sigma: 0
)";
  const Scene scene = LoadScene(dir + "/wall.yaml");
  const Scan scan = SimulateScan(scene.CombinedMesh(), scene.scanner);
  const auto tree = BuildOctoMap(scan, 0.1);
  EXPECT_EQ(CellAt(*tree, {2.5, 0.0, 0.0}), CellState::kFree);
  EXPECT_EQ(CellAt(*tree, {5.02, 0.0, 0.0}), CellState::kOccupied);
  EXPECT_EQ(CellAt(*tree, {6.5, 0.0, 0.0}), CellState::kUnknown);
  EXPECT_EQ(CellAt(*tree, {-2.0, 0.0, 3.0}), CellState::kUnknown);  // never in view
}

TEST(LoadEnvironment, RealScanFromAnotherProjectLoadsAndFilters) {
  CG_SKIP_WITHOUT_TESTDATA();
  EnvironmentOptions options;
  options.processing.working_area = {Eigen::Vector3d::Constant(-100), Eigen::Vector3d::Constant(100)};
  options.processing.min_spacing = 0.05;
  EnvironmentReport report;
  const EnvironmentModel env = LoadEnvironment(test::TestData("scans/pcl_data/room_scan1.pcd"), options, &report);
  EXPECT_EQ(report.raw_points, 112586u);
  EXPECT_GT(env.cloud.size(), 1000u);
  EXPECT_LT(env.cloud.size(), report.raw_points);
  ASSERT_TRUE(env.octree);
  // A tighter working area crops.
  options.processing.working_area = {env.bounds.min, env.bounds.center()};
  EXPECT_LT(LoadEnvironment(test::TestData("scans/pcl_data/room_scan1.pcd"), options).cloud.size(), env.cloud.size());
}

TEST(LiveEnvironment, MergesANewScanWhileReadersKeepTheOldVersion) {
  const Scene scene = LoadScene(PaperScene());
  ScannerConfig first = scene.scanner;
  first.tilt_end = 20 * M_PI / 180;
  ScannerConfig second = scene.scanner;
  second.tilt_start = 20 * M_PI / 180;
  EnvironmentOptions options;
  options.processing = scene.processing;
  LiveEnvironment live(BuildEnvironment(SimulateScan(scene.CombinedMesh(), first), options, nullptr), options);
  const auto before = live.Current();
  std::atomic<std::size_t> reads{0};
  // A jthread: asked to stop and joined on every path out of the test (Merge throwing, a failed
  // ASSERT), so a failure reports itself instead of ending in std::terminate.
  std::jthread reader([&](std::stop_token stop) {
    while (!stop.stop_requested()) {
      const auto snapshot = live.Current();
      ASSERT_FALSE(snapshot->cloud.empty());
      ++reads;
    }
  });
  const double seconds = live.Merge(SimulateScan(scene.CombinedMesh(), second), nullptr);
  reader.request_stop();
  reader.join();
  const auto after = live.Current();
  EXPECT_EQ(after->version, before->version + 1);
  EXPECT_GT(after->cloud.size(), before->cloud.size());
  EXPECT_GT(seconds, 0.0);
  EXPECT_GT(reads.load(), 0u);
  EXPECT_EQ(before->version, 0u);  // the old snapshot is untouched
}

TEST(LoadScene, BadFilesNameTheFileAndKey) {
  const std::string dir = test::TempDir("bad_scenes");
  auto message = [&](const std::string& name, const std::string& body) {
    std::ofstream(dir + "/" + name) << body;
    try {
      LoadScene(dir + "/" + name);
    } catch (const LoadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message("prim.yaml", "scene:\n  objects:\n    - {type: pyramid, size: [1, 1, 1]}\n"),
              AllOf(HasSubstr("prim.yaml"), HasSubstr("objects[0].type"), HasSubstr("pyramid")));
  EXPECT_THAT(message("mesh.yaml", "scene:\n  objects:\n    - {type: mesh, file: nowhere.stl}\n"),
              AllOf(HasSubstr("mesh.yaml"), HasSubstr("objects[0].file"), HasSubstr("nowhere.stl")));
  EXPECT_THAT(message("res.yaml", "scene:\n  objects:\n    - {type: box, size: [1, 1, 1]}\n  processing:\n    octomap_resolution: -0.05\n"),
              AllOf(HasSubstr("res.yaml"), HasSubstr("processing.octomap_resolution")));
  EXPECT_THAT(message("inside.yaml",
                      "scene:\n  objects:\n    - {name: block, type: box, size: [2, 2, 2]}\n  scanner:\n    pose: {xyz: [0.1, 0, 0]}\n"),
              AllOf(HasSubstr("inside.yaml"), HasSubstr("scanner.pose"), HasSubstr("block")));
  EXPECT_THAT(message("size.yaml", "scene:\n  objects:\n    - {type: box, size: [1, 0, 1]}\n"),
              AllOf(HasSubstr("size.yaml"), HasSubstr("objects[0].size")));
  EXPECT_THAT(message("key.yaml", "scene:\n  objects:\n    - {type: box, size: [1, 1, 1], colour: red}\n"),
              AllOf(HasSubstr("key.yaml"), HasSubstr("objects[0].colour")));
  EXPECT_THAT(message("yaml.yaml", "scene: [\n"), HasSubstr("yaml.yaml:"));
  EXPECT_THAT(message("none.yaml", "scene:\n  name: x\n"), AllOf(HasSubstr("none.yaml"), HasSubstr("objects")));
  // Each number finite, together beyond the scene's reach: a box of 1e300 m cast no ray (its
  // corners were infinite in float) and a scanner there aborted the ray caster.
  const std::string box = "scene:\n  objects:\n    - {name: floor, type: box, size: [40, 40, 0.1]}\n";
  EXPECT_THAT(message("huge.yaml", box + "    - {name: wall, type: box, size: [1e300, 1, 1]}\n"),
              AllOf(HasSubstr("huge.yaml: scene.objects[1]"), HasSubstr("object 'wall' reaches 5.000e+299 m"), HasSubstr("within 10000 m")));
  EXPECT_THAT(message("far.yaml", box + "    - {name: post, type: cylinder, radius: 1, length: 2, pose: {xyz: [2e4, 0, 1]}}\n"),
              AllOf(HasSubstr("far.yaml: scene.objects[1]"), HasSubstr("object 'post' reaches 2.000e+04 m")));
  EXPECT_THAT(message("plane.yaml", box + "    - {type: plane, size: 1e300}\n"), HasSubstr("plane.yaml: scene.objects[1]"));
  EXPECT_THAT(message("scale.yaml", box + "    - {type: mesh, file: " + test::SourcePath("models/hiab_xs033/meshes/grabber.stl") +
                                        ", scale: [1e300, 1, 1]}\n"),
              HasSubstr("scale.yaml: scene.objects[1]"));
  EXPECT_THAT(message("scanner.yaml", box + "  scanner:\n    pose: {xyz: [1e300, 0, 2]}\n"),
              AllOf(HasSubstr("scanner.yaml: scene.scanner.pose"), HasSubstr("within 10000 m")));
  EXPECT_THAT(message("offset.yaml", box + "  scanner:\n    pose: {xyz: [5, 0, 2]}\n    optical_offset: [0, 0, 1e300]\n"),
              AllOf(HasSubstr("offset.yaml: scene.scanner.optical_offset"), HasSubstr("within 10 m of the tilt axis")));
}

TEST(LoadOctoMap, BadFilesNameTheFile) {
  const std::string dir = test::TempDir("bad_octomaps");
  std::ofstream(dir + "/junk.bt") << "hello";
  EXPECT_THROW(LoadOctoMap(dir + "/junk.bt"), LoadError);
  EXPECT_THROW(LoadOctoMap(dir + "/missing.bt"), LoadError);
  std::ofstream(dir + "/cut.bt") << "# Octomap OcTree binary file\nid OcTree\nsize 100\nres 0.1\ndata\n\x01\x02";
  try {
    LoadOctoMap(dir + "/cut.bt");
    FAIL() << "a truncated map loaded";
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), HasSubstr("cut.bt"));
  }
}

// A .bt file whose root has eight leaf children: each child is an eighth of OctoMap's whole key
// space (32768³ cells). Bits per child: 01 free, 10 occupied (OctoMap's binary format).
std::string WholeKeySpaceMap(const std::string& path, const char* res, unsigned char children) {
  std::ofstream(path, std::ios::binary) << "# Octomap OcTree binary file\nid OcTree\nsize 9\nres " << res << "\ndata\n"
                                        << children << children;
  return path;
}

std::string ErrorOfLoad(const std::string& path, const EnvironmentOptions& options) {
  return test::ErrorOf([&] { LoadEnvironment(path, options); });
}

TEST(LoadOctoMap, AMapReachingTheKeySpaceEdgeOrTooLargeToExpandIsAnErrorNotACrashOrAHang) {
  const std::string dir = test::TempDir("huge_octomaps");
  EnvironmentOptions options;
  // All free, to the key space's edge: OctoMap's bounding-box iterator crashed on it (SIGSEGV).
  const std::string free_map = WholeKeySpaceMap(dir + "/free.bt", "0.1", 0x55);
  const auto tree = LoadOctoMap(free_map);
  const Aabb everywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};
  EXPECT_TRUE(OccupiedVoxelCentres(*tree, everywhere, false).empty());
  EXPECT_THAT(ErrorOfLoad(free_map, options), HasSubstr("no occupied"));
  // All occupied: 2.8e14 cells at full resolution, which expanded would hang and exhaust memory.
  const std::string full_map = WholeKeySpaceMap(dir + "/full.bt", "0.1", 0xaa);
  EXPECT_THAT(ErrorOfLoad(full_map, options), AllOf(HasSubstr("full.bt"), HasSubstr("more than 100000000 cells")));
  // The same map cropped to a small area gives exactly that area's cells, quickly.
  const Aabb small{Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.999, 0.499, 0.299)};
  EXPECT_EQ(OccupiedVoxelCentres(*LoadOctoMap(full_map), small, false).size(), 10u * 5u * 3u);
  // A resolution no crane map has.
  EXPECT_THAT(ErrorOfLoad(WholeKeySpaceMap(dir + "/fine.bt", "1e-30", 0xaa), options), AllOf(HasSubstr("fine.bt"), HasSubstr("resolution 1e-30")));
}

TEST(LoadOctoMap, AFreeLeafWhoseOuterFacesLieBeyondTheKeySpaceHasNoFrontierAndEndsAtOnce) {
  // One free root leaf (a full .ot stores a leaf as its log-odds and an empty child mask): its six
  // outer faces lie just outside the key space, empty along one axis and 65536 cells wide along
  // the other two. Walking such a face cell by cell took minutes before finding nothing.
  const std::string path = test::TempDir("root_leaf_octomap") + "/root_leaf.ot";
  const float log_odds = -2.0f;
  {
    std::ofstream f(path, std::ios::binary);
    f << "# Octomap OcTree file\nid OcTree\nsize 1\nres 0.4\ndata\n";
    f.write(reinterpret_cast<const char*>(&log_odds), sizeof log_odds);
    f.put('\0');
  }
  const auto tree = LoadOctoMap(path);
  ASSERT_EQ(tree->size(), 1u);
  const Aabb everywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};
  const Aabb yard{Eigen::Vector3d(-10, -10, -1), Eigen::Vector3d(10, 10, 10)};
  for (const Aabb& area : {everywhere, yard}) {
    EXPECT_TRUE(OccupiedVoxelCentres(*tree, area, true).empty());
    UnknownSpaceReport report;
    EXPECT_TRUE(UnknownSpaceCentres(*tree, area, {Eigen::Vector3d(0, 0, 2)}, UnknownSpace::kShadow, &report).empty());
    EXPECT_EQ(report.frontier_cells, 0u);
  }
}

}  // namespace
}  // namespace craneguard
