#include "environment/octree_keys.h"

#include <algorithm>
#include <cmath>

#include "common/number_text.h"
#include "craneguard/common/error.h"

namespace craneguard::internal {

int64_t KeyBox::Count() const {
  int64_t n = 1;
  for (int a = 0; a < 3; ++a) n *= std::max<int64_t>(0, hi[a] - lo[a] + 1);
  return n;
}

KeyBox KeyBox::Intersection(const KeyBox& other) const {
  KeyBox r;
  for (int a = 0; a < 3; ++a) {
    r.lo[a] = std::max(lo[a], other.lo[a]);
    r.hi[a] = std::min(hi[a], other.hi[a]);
  }
  return r;
}

std::optional<MapWindow> WindowOf(const octomap::OcTree& tree, const Aabb& area) {
  if (tree.size() == 0) return std::nullopt;
  const double res = tree.getResolution();
  const int64_t max_val = int64_t{1} << (tree.getTreeDepth() - 1);  // OctoMap's tree_max_val
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  const double edge = (static_cast<double>(max_val) - 0.5) * res;  // the outermost cell centres
  const Aabb key_space{Eigen::Vector3d::Constant(-edge), Eigen::Vector3d::Constant(edge)};
  const Aabb clamped =
      area.Intersection({Eigen::Vector3d(x0, y0, z0).array() - res, Eigen::Vector3d(x1, y1, z1).array() + res}).Intersection(key_space);
  if (clamped.empty()) return std::nullopt;
  MapWindow w;
  w.lo = octomap::point3d(static_cast<float>(clamped.min.x()), static_cast<float>(clamped.min.y()), static_cast<float>(clamped.min.z()));
  w.hi = octomap::point3d(static_cast<float>(clamped.max.x()), static_cast<float>(clamped.max.y()), static_cast<float>(clamped.max.z()));
  const double max_key = static_cast<double>(2 * max_val - 1);
  for (int a = 0; a < 3; ++a) {
    // A key's centre is (k - max_val + 0.5)·res, so centre ≥ min ⇔ k ≥ min/res + max_val - 0.5.
    const double lo = std::ceil(clamped.min[a] / res + static_cast<double>(max_val) - 0.5) - 1;
    const double hi = std::floor(clamped.max[a] / res + static_cast<double>(max_val) - 0.5) + 1;
    w.keys.lo[a] = static_cast<int64_t>(std::clamp(lo, 0.0, max_key));
    w.keys.hi[a] = static_cast<int64_t>(std::clamp(hi, 0.0, max_key));
  }
  return w;
}

KeyBox LeafKeys(const octomap::OcTree& tree, const octomap::OcTree::leaf_bbx_iterator& it) {
  const int64_t span = int64_t{1} << (tree.getTreeDepth() - it.getDepth());  // leaf size in finest cells
  const octomap::OcTreeKey base = it.getIndexKey();
  KeyBox leaf;
  for (int a = 0; a < 3; ++a) {
    leaf.lo[a] = base[a];
    leaf.hi[a] = base[a] + span - 1;
  }
  return leaf;
}

octomap::OcTreeKey MakeKey(int64_t x, int64_t y, int64_t z) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(x), static_cast<octomap::key_type>(y), static_cast<octomap::key_type>(z));
}

namespace {

// The two faces just outside a leaf along `axis`, cut to the window.
std::array<KeyBox, 2> OuterFaces(const KeyBox& leaf, int axis, const KeyBox& window) {
  std::array<KeyBox, 2> faces{leaf, leaf};
  faces[0].lo[axis] = faces[0].hi[axis] = leaf.lo[axis] - 1;
  faces[1].lo[axis] = faces[1].hi[axis] = leaf.hi[axis] + 1;
  return {faces[0].Intersection(window), faces[1].Intersection(window)};
}

}  // namespace

namespace {

[[noreturn]] void FrontierTooLarge(const octomap::OcTree& tree, int64_t budget, const std::string& source) {
  throw LoadError(source, "the unknown frontier of its free voxels inside the area has more than " + std::to_string(budget) +
                              " cells at its resolution of " + NumberText(tree.getResolution()) +
                              " m (crop the area or coarsen the map)");
}

// The same keys from the index: the leaves the window's bounding-box walk visits are the free
// cells of the index inside the window's key range (every leaf is one finest cell).
SortedKeys IndexedFrontierKeys(const octomap::OcTree& tree, const MapWindow& window, int64_t budget, const std::string& source,
                               const FinestLeafIndex& index) {
  SortedKeys frontier;
  octomap::OcTreeKey min_key, max_key;
  if (!tree.coordToKeyChecked(window.lo, min_key) || !tree.coordToKeyChecked(window.hi, max_key)) return frontier;
  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max<int64_t>(min_key[a], index.lo()[a]);
    hi[a] = std::min<int64_t>(max_key[a], index.hi()[a]);
  }
  const KeyBox& w = window.keys;
  auto inside = [&w](int64_t x, int64_t y, int64_t z) {
    return x >= w.lo[0] && x <= w.hi[0] && y >= w.lo[1] && y <= w.hi[1] && z >= w.lo[2] && z <= w.hi[2];
  };
  int64_t cells = 0;
  for (int64_t z = lo[2]; z <= hi[2]; ++z)
    for (int64_t y = lo[1]; y <= hi[1]; ++y) {
      const uint8_t* row = index.cells().data() + index.Offset(index.lo()[0], y, z);
      for (int64_t x = lo[0]; x <= hi[0]; ++x) {
        if (row[x - index.lo()[0]] != FinestLeafIndex::kFree) continue;
        const int64_t n[6][3] = {{x - 1, y, z}, {x + 1, y, z}, {x, y - 1, z}, {x, y + 1, z}, {x, y, z - 1}, {x, y, z + 1}};
        for (const auto& c : n) {
          if (!inside(c[0], c[1], c[2])) continue;
          ++cells;
          if (index.At(c[0], c[1], c[2]) == FinestLeafIndex::kUnknown) frontier.push_back(MakeKey(c[0], c[1], c[2]));
        }
        if (cells > budget) FrontierTooLarge(tree, budget, source);
      }
    }
  std::sort(frontier.begin(), frontier.end(), KeyLess{});
  frontier.erase(std::unique(frontier.begin(), frontier.end()), frontier.end());
  return frontier;
}

}  // namespace

SortedKeys FrontierKeys(const octomap::OcTree& tree, const MapWindow& window, int64_t budget, const std::string& source,
                        const FinestLeafIndex* index) {
  if (index && index->valid()) return IndexedFrontierKeys(tree, window, budget, source, *index);
  // Count first: a coarse free leaf's faces hold up to 2^30 cells each.
  int64_t cells = 0;
  for (auto it = tree.begin_leafs_bbx(window.lo, window.hi), end = tree.end_leafs_bbx(); it != end; ++it) {
    if (tree.isNodeOccupied(*it)) continue;
    const KeyBox leaf = LeafKeys(tree, it);
    for (int axis = 0; axis < 3; ++axis)
      for (const KeyBox& face : OuterFaces(leaf, axis, window.keys)) cells += face.Count();
    if (cells > budget) FrontierTooLarge(tree, budget, source);
  }
  KeySet frontier;
  for (auto it = tree.begin_leafs_bbx(window.lo, window.hi), end = tree.end_leafs_bbx(); it != end; ++it) {
    if (tree.isNodeOccupied(*it)) continue;
    const KeyBox leaf = LeafKeys(tree, it);
    for (int axis = 0; axis < 3; ++axis)
      for (const KeyBox& face : OuterFaces(leaf, axis, window.keys))
        ForEachKey(face, [&](const octomap::OcTreeKey& key) {
          if (tree.search(key) == nullptr) frontier.insert(key);
        });
  }
  return SortedKeys(frontier.begin(), frontier.end());
}

}  // namespace craneguard::internal
