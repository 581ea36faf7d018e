#include "craneguard/environment/unknown_space.h"

#include <algorithm>
#include <iterator>
#include <optional>

#include "craneguard/common/error.h"
#include "craneguard/io/cloud_io.h"
#include "common/number_text.h"
#include "environment/finest_leaf_index.h"
#include "environment/octree_keys.h"

namespace craneguard {

const char* ToString(UnknownSpace mode) {
  switch (mode) {
    case UnknownSpace::kOff: return "off";
    case UnknownSpace::kShadow: return "shadow";
    case UnknownSpace::kAll: return "all";
  }
  return "?";
}

UnknownSpace ParseUnknownSpace(const std::string& text, const std::string& where) {
  if (text == "off") return UnknownSpace::kOff;
  if (text == "shadow") return UnknownSpace::kShadow;
  if (text == "all") return UnknownSpace::kAll;
  throw LoadError(where, "must be off, shadow or all, got '" + text + "'");
}

std::vector<Eigen::Vector3d> DistinctOrigins(const std::vector<Eigen::Vector3d>& origins_W, double spacing) {
  std::vector<Eigen::Vector3d> kept;
  for (const auto& o : origins_W) {
    bool near = false;
    for (const auto& k : kept) near = near || (k - o).norm() < spacing;
    if (!near && o.allFinite()) kept.push_back(o);
  }
  return kept;
}

PointCloud UnknownSpaceCentres(const octomap::OcTree& tree, const Aabb& area, const std::vector<Eigen::Vector3d>& origins_W,
                               UnknownSpace mode, UnknownSpaceReport* report, const std::string& source, std::size_t max_cells,
                               std::size_t max_ray_cells) {
  UnknownSpaceReport local;
  UnknownSpaceReport& r = report ? *report : local;
  r = UnknownSpaceReport{};
  PointCloud cloud;
  if (mode == UnknownSpace::kOff) return cloud;
  const std::optional<internal::MapWindow> window = internal::WindowOf(tree, area);
  if (!window) return cloud;
  if (max_cells == 0 || max_cells > kMaxCloudPoints) max_cells = kMaxCloudPoints;
  const internal::FinestLeafIndex index(tree);
  internal::SortedKeys frontier = internal::FrontierKeys(tree, *window, static_cast<int64_t>(max_cells), source, &index);
  // The working area's boundary is no frontier: only cells inside it count.
  frontier.erase(std::remove_if(frontier.begin(), frontier.end(),
                                [&](const octomap::OcTreeKey& k) {
                                  const octomap::point3d c = tree.keyToCoord(k);
                                  return !area.Contains(Eigen::Vector3d(c.x(), c.y(), c.z()));
                                }),
                 frontier.end());
  r.frontier_cells = frontier.size();
  // Each frontier cell casts a ray to each sensor origin: bound the cells they cross before
  // casting (a fine map over a wide area is minutes of work, which must be an error, not a hang).
  if (mode == UnknownSpace::kShadow && !origins_W.empty()) {
    const double res = tree.getResolution();
    double ray_cells = 0;
    for (const auto& k : frontier) {
      const octomap::point3d c = tree.keyToCoord(k);
      for (const Eigen::Vector3d& o : origins_W) ray_cells += (Eigen::Vector3d(c.x(), c.y(), c.z()) - o).norm() / res + 1;
    }
    if (ray_cells > static_cast<double>(max_ray_cells))
      throw LoadError(source, "the shadow test would cast rays through " + internal::NumberText(ray_cells) + " cells, more than " +
                                  std::to_string(max_ray_cells) + " (" + std::to_string(frontier.size()) + " frontier cells, " +
                                  std::to_string(origins_W.size()) + " sensor origins, resolution " + internal::NumberText(res) +
                                  " m; crop the area or coarsen the map)");
  }
  std::vector<float> xyz;
  octomap::KeyRay ray;
  for (const auto& k : frontier) {
    const octomap::point3d c = tree.keyToCoord(k);
    bool shadow = mode == UnknownSpace::kAll || origins_W.empty();
    for (std::size_t o = 0; !shadow && o < origins_W.size(); ++o) {
      const octomap::point3d origin(static_cast<float>(origins_W[o].x()), static_cast<float>(origins_W[o].y()),
                                    static_cast<float>(origins_W[o].z()));
      if (!tree.computeRayKeys(origin, c, ray)) continue;
      for (const auto& cell : ray) {
        bool occupied;
        if (index.valid()) {
          occupied = index.At(cell) == internal::FinestLeafIndex::kOccupied;
        } else {
          const octomap::OcTreeNode* node = tree.search(cell);
          occupied = node && tree.isNodeOccupied(node);
        }
        if (occupied) {
          shadow = true;
          break;
        }
      }
    }
    if (!shadow) {
      ++r.never_observed_cells;
      continue;
    }
    ++r.shadow_cells;
    xyz.insert(xyz.end(), {c.x(), c.y(), c.z()});
  }
  cloud.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return cloud;
}

}  // namespace craneguard
