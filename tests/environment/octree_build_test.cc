// A scan's OctoMap built through the flat grid is the tree the per-update insertion builds (the
// same leaves with the same log-odds, bit for bit), and the frontier and shadow cells found
// through the flat leaf index are the ones the tree searches find.

#include <algorithm>
#include <array>
#include <cstring>
#include <map>

#include <gtest/gtest.h>

#include "craneguard/environment/occupancy_map.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/environment/unknown_space.h"
#include "test_paths.h"

namespace craneguard {
namespace {

uint32_t Bits(float v) {
  uint32_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// Every node of the tree (leaves and inner nodes) by its key and depth, with its log-odds' bits.
std::map<std::tuple<int, int, int, unsigned>, uint32_t> Nodes(const octomap::OcTree& tree) {
  std::map<std::tuple<int, int, int, unsigned>, uint32_t> nodes;
  for (auto it = tree.begin_tree(), end = tree.end_tree(); it != end; ++it)
    nodes[{it.getKey()[0], it.getKey()[1], it.getKey()[2], it.getDepth()}] = Bits(it->getLogOdds());
  return nodes;
}

// Every 8th beam of the paper scene's scan (returns and no-return beams): its lines and
// surfaces, at a cost a unit test can take.
Scan PaperScan() {
  const Scene scene = LoadScene(test::SourcePath("models/scenes/paper.yaml"));
  const Scan full = SimulateScan(scene.CombinedMesh(), scene.scanner);
  Scan scan;
  scan.origins_W = full.origins_W;
  std::vector<float> xyz;
  for (Eigen::Index i = 0; i < full.points.points.cols(); i += 8) {
    xyz.insert(xyz.end(), {full.points.points(0, i), full.points.points(1, i), full.points.points(2, i)});
    scan.line.push_back(full.line[static_cast<std::size_t>(i)]);
  }
  scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  for (std::size_t k = 0; k < full.no_return_dir_W.size(); k += 8) {
    scan.no_return_dir_W.push_back(full.no_return_dir_W[k]);
    scan.no_return_line.push_back(full.no_return_line[k]);
  }
  return scan;
}

TEST(OctreeBuild, TheFlatGridBuildsTheTreeThePerUpdateInsertionBuilds) {
  const Scan scan = PaperScan();
  // A box holding the whole scan clips nothing: it differs from no box only in the path taken
  // (no box is too large for the flat grid, so each update goes through the tree).
  const Aabb everything{Eigen::Vector3d::Constant(-60), Eigen::Vector3d::Constant(60)};
  for (double max_range : {-1.0, 4.0}) {
    const auto flat = BuildOctoMap(scan, 0.2, max_range, &everything, 3.0);
    const auto through_tree = BuildOctoMap(scan, 0.2, max_range, nullptr, 3.0);
    ASSERT_GT(flat->getNumLeafNodes(), 2000u);
    EXPECT_EQ(flat->size(), through_tree->size());
    EXPECT_TRUE(Nodes(*flat) == Nodes(*through_tree)) << "max_range " << max_range;
  }
}

TEST(OctreeBuild, TheLeafIndexFindsTheFrontierAndShadowTheTreeSearchFinds) {
  const Scan scan = PaperScan();
  const Aabb area{Eigen::Vector3d(-3, -3, 0), Eigen::Vector3d(5, 3, 2.5)};
  const auto tree = BuildOctoMap(scan, 0.1, -1, &area, 0.0);
  // Every leaf of a scan's map is a finest cell: the flat index serves it. Pruned, the same map
  // has coarse leaves: the index declines it and the tree is searched.
  const auto coarse_leaves = [](const octomap::OcTree& t) {
    int n = 0;
    for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it) n += it.getDepth() != t.getTreeDepth();
    return n;
  };
  ASSERT_EQ(coarse_leaves(*tree), 0);
  octomap::OcTree pruned(*tree);
  pruned.prune();
  ASSERT_GT(coarse_leaves(pruned), 100);
  const std::vector<Eigen::Vector3d> origins = DistinctOrigins(scan.origins_W);
  for (UnknownSpace mode : {UnknownSpace::kShadow, UnknownSpace::kAll}) {
    UnknownSpaceReport indexed_report, searched_report;
    const PointCloud indexed = UnknownSpaceCentres(*tree, area, origins, mode, &indexed_report, "map");
    const PointCloud searched = UnknownSpaceCentres(pruned, area, origins, mode, &searched_report, "map");
    ASSERT_GT(indexed.size(), 100u);
    EXPECT_TRUE(indexed.points == searched.points) << ToString(mode);
    EXPECT_EQ(indexed_report.frontier_cells, searched_report.frontier_cells);
    EXPECT_EQ(indexed_report.shadow_cells, searched_report.shadow_cells);
  }
  // A pruned leaf gives its cells in another order: compared as sets.
  const auto sorted = [](const PointCloud& c) {
    std::vector<std::array<float, 3>> p;
    for (Eigen::Index i = 0; i < c.points.cols(); ++i) p.push_back({c.points(0, i), c.points(1, i), c.points(2, i)});
    std::sort(p.begin(), p.end());
    return p;
  };
  const PointCloud indexed = OccupiedVoxelCentres(*tree, area, true);
  EXPECT_GT(indexed.size(), 100u);
  EXPECT_TRUE(sorted(indexed) == sorted(OccupiedVoxelCentres(pruned, area, true)));
}

}  // namespace
}  // namespace craneguard
