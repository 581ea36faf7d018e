#pragma once
// OctoMap key arithmetic shared by the voxel-centre and unknown-space extraction: boxes of
// finest-level keys, clamping to what a map can address, and the unknown frontier of its free
// leaves. Everything here is bounded by the area asked for, not by how coarse a map's pruned
// leaves are (a hostile file's root leaf stands for 2^48 cells), and counts before it expands.

#include <array>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <octomap/OcTree.h>

#include "craneguard/geometry/box.h"
#include "environment/finest_leaf_index.h"

namespace craneguard::internal {

/// A box of finest-level keys, inclusive, in 64-bit so that one past the key range (-1, 65536)
/// is representable and simply falls outside.
struct KeyBox {
  std::array<int64_t, 3> lo{}, hi{};
  /// Cells in the box (≤ 2^48: no overflow); 0 when empty.
  int64_t Count() const;
  KeyBox Intersection(const KeyBox& other) const;
};

struct KeyLess {
  bool operator()(const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) const {
    return std::tie(a[0], a[1], a[2]) < std::tie(b[0], b[1], b[2]);
  }
};
using KeySet = std::set<octomap::OcTreeKey, KeyLess>;
/// Keys sorted by KeyLess, each once.
using SortedKeys = std::vector<octomap::OcTreeKey>;

/// The part of the map's leaves a query over `area` visits, as metric bounds for OctoMap's
/// bounding-box iterator and as keys; nullopt when nothing of the map is in the area. The
/// metric box stays inside the key space: OctoMap's iterator, given a corner outside it, starts
/// with no tree and is dereferenced (a map whose leaves reach the key space's edge).
struct MapWindow {
  octomap::point3d lo, hi;
  KeyBox keys;  ///< cells whose centres may lie in the area (one cell of slack each side)
};
std::optional<MapWindow> WindowOf(const octomap::OcTree& tree, const Aabb& area);

/// The finest-level keys a leaf covers.
KeyBox LeafKeys(const octomap::OcTree& tree, const octomap::OcTree::leaf_bbx_iterator& it);

octomap::OcTreeKey MakeKey(int64_t x, int64_t y, int64_t z);

/// Calls f(key) for every key of the box, and never loops when it is empty: a box empty along one
/// axis but 2^16 wide along the others (the outer face of a coarse leaf at the key space's edge)
/// would otherwise spin through 2^32 empty inner loops.
template <class F>
void ForEachKey(const KeyBox& box, F&& f) {
  if (box.Count() == 0) return;
  for (int64_t i = box.lo[0]; i <= box.hi[0]; ++i)
    for (int64_t j = box.lo[1]; j <= box.hi[1]; ++j)
      for (int64_t k = box.lo[2]; k <= box.hi[2]; ++k) f(MakeKey(i, j, k));
}

/// The unknown cells inside the window that share a face with a free leaf: the frontier of what
/// the scanner saw. `budget` cells at most, else LoadError naming `source`. With a valid `index` of
/// the tree, one pass over its cells instead of a tree search per neighbour (the same keys).
SortedKeys FrontierKeys(const octomap::OcTree& tree, const MapWindow& window, int64_t budget, const std::string& source,
                        const FinestLeafIndex* index = nullptr);

}  // namespace craneguard::internal
