#include "craneguard/environment/unknown_space.h"

#include <set>
#include <tuple>

#include "craneguard/common/error.h"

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
                               UnknownSpace mode, UnknownSpaceReport* report) {
  UnknownSpaceReport local;
  UnknownSpaceReport& r = report ? *report : local;
  r = UnknownSpaceReport{};
  PointCloud cloud;
  if (mode == UnknownSpace::kOff || tree.size() == 0) return cloud;
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  const double res = tree.getResolution();
  const Aabb clamped = area.Intersection({Eigen::Vector3d(x0, y0, z0).array() - res, Eigen::Vector3d(x1, y1, z1).array() + res});
  if (clamped.empty()) return cloud;
  auto less = [](const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) { return std::tie(a[0], a[1], a[2]) < std::tie(b[0], b[1], b[2]); };
  std::set<octomap::OcTreeKey, decltype(less)> frontier(less);
  const unsigned max_depth = tree.getTreeDepth();
  const octomap::point3d lo(static_cast<float>(clamped.min.x()), static_cast<float>(clamped.min.y()), static_cast<float>(clamped.min.z()));
  const octomap::point3d hi(static_cast<float>(clamped.max.x()), static_cast<float>(clamped.max.y()), static_cast<float>(clamped.max.z()));
  for (auto it = tree.begin_leafs_bbx(lo, hi), end = tree.end_leafs_bbx(); it != end; ++it) {
    if (tree.isNodeOccupied(*it)) continue;
    const unsigned span = 1u << (max_depth - it.getDepth());
    const octomap::OcTreeKey base = it.getIndexKey();
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side)
        for (unsigned i = 0; i < span; ++i)
          for (unsigned j = 0; j < span; ++j) {
            octomap::OcTreeKey k = base;
            const int u = (axis + 1) % 3, v = (axis + 2) % 3;
            k[u] = static_cast<octomap::key_type>(base[u] + i);
            k[v] = static_cast<octomap::key_type>(base[v] + j);
            k[axis] = static_cast<octomap::key_type>(side == 0 ? base[axis] - 1 : base[axis] + span);
            if (tree.search(k) != nullptr) continue;
            const octomap::point3d c = tree.keyToCoord(k);
            // The working area's boundary is no frontier: only cells inside it count.
            if (area.Contains(Eigen::Vector3d(c.x(), c.y(), c.z()))) frontier.insert(k);
          }
  }
  r.frontier_cells = frontier.size();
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
        const octomap::OcTreeNode* node = tree.search(cell);
        if (node && tree.isNodeOccupied(node)) {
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
