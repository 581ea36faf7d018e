#pragma once
/// @file
/// OctoMap occupancy maps from scans: free space carved along each beam from its sensor origin,
/// unknown space left unknown; .bt/.ot files; environment clouds from occupied voxels.

#include <memory>
#include <string>

#include <octomap/OcTree.h>

#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// Inserts every scan line with its own sensor origin (octomap::OcTree::insertPointCloud).
/// Each beam marks the cells it crosses free and its end cell occupied, as
/// octomap::OcTree::insertPointCloud does (a cell both hit and crossed in one scan line counts as
/// hit). Returns farther than `max_range` (m; ≤ 0: no limit) only carve free space up to it.
/// With `limit`, only the part of each beam inside that box is inserted, so the map covers the
/// box at a fraction of the cost. (OctoMap's own bounding-box mode drops beams that end outside
/// the box entirely, which would leave the space above a shadow unknown.)
/// @throws ArgumentError for resolution ≤ 0.
std::shared_ptr<octomap::OcTree> BuildOctoMap(const Scan& scan, double resolution, double max_range = -1,
                                              const Aabb* limit = nullptr, double no_return_range = 0);

/// Adds a scan to an existing map.
/// With `no_return_range` > 0, beams without an echo carve free space up to that range (a clear
/// sky is free space; without this the space above the scanner's returns stays unknown).
void InsertScan(const Scan& scan, octomap::OcTree* tree, double max_range = -1, const Aabb* limit = nullptr,
                double no_return_range = 0);

/// Marks every point occupied without carving (for clouds that carry no sensor origin).
std::shared_ptr<octomap::OcTree> OctoMapFromPoints(const PointCloud& cloud, double resolution);

/// Writes .bt (binary: occupied/free only) or .ot (full, with probabilities), by extension.
/// @throws LoadError naming the file.
void SaveOctoMap(const octomap::OcTree& tree, const std::string& path);
/// The resolutions a map file may have, in meters.
inline constexpr double kMinOctoMapResolution_m = 0.001;
inline constexpr double kMaxOctoMapResolution_m = 10.0;

/// Reads .bt or .ot. Its nodes are walked before the octomap library reads them (the library
/// recurses once per nested node). @throws LoadError naming the file when missing, malformed,
/// truncated, nested deeper than OctoMap's 16 levels, with a node count other than its header's
/// size, not an OcTree or with a resolution outside kMinOctoMapResolution_m .. kMaxOctoMapResolution_m.
std::shared_ptr<octomap::OcTree> LoadOctoMap(const std::string& path);

/// Centres of the occupied leaf voxels inside `area` (at full resolution). With
/// `conservative_unknown`, also the unknown voxels inside `area` that border a free voxel: the
/// surface of the space the scanner never saw, which a cautious controller must treat as solid.
/// Only the cells inside `area` are expanded from a pruned leaf.
/// @throws LoadError naming `source` when more than `max_cells` (default kMaxCloudPoints) cells
///         would come out; they are counted before any is expanded.
PointCloud OccupiedVoxelCentres(const octomap::OcTree& tree, const Aabb& area, bool conservative_unknown,
                                const std::string& source = "the OctoMap", std::size_t max_cells = 0);

/// What a cell of the map is at a point.
enum class CellState { kUnknown, kFree, kOccupied };
CellState CellAt(const octomap::OcTree& tree, const Eigen::Vector3d& p_W);

}  // namespace craneguard
