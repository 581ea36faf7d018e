#include "environment/finest_leaf_index.h"

#include <algorithm>

namespace craneguard::internal {

FinestLeafIndex::FinestLeafIndex(const octomap::OcTree& tree, int64_t max_cells) {
  const unsigned finest = tree.getTreeDepth();
  // One walk: the leaves' keys (48 bits) and their occupancy (bit 48), then the box, then the cells.
  std::vector<uint64_t> leaves;
  leaves.reserve(tree.getNumLeafNodes());
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (it.getDepth() != finest) return;  // a pruned or coarse leaf: not indexed
    const octomap::OcTreeKey k = it.getKey();
    leaves.push_back(uint64_t{k[0]} | uint64_t{k[1]} << 16 | uint64_t{k[2]} << 32 |
                     (tree.isNodeOccupied(*it) ? uint64_t{1} << 48 : 0));
  }
  if (leaves.empty()) {
    valid_ = true;
    return;
  }
  int64_t lo[3] = {65535, 65535, 65535}, hi[3] = {0, 0, 0};
  for (uint64_t l : leaves)
    for (int a = 0; a < 3; ++a) {
      const auto v = static_cast<int64_t>((l >> (16 * a)) & 0xffff);
      lo[a] = std::min(lo[a], v);
      hi[a] = std::max(hi[a], v);
    }
  const int64_t count = (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1);  // ≤ 2^48
  if (count > max_cells) return;
  std::copy(lo, lo + 3, lo_);
  std::copy(hi, hi + 3, hi_);
  nx_ = hi[0] - lo[0] + 1;
  ny_ = hi[1] - lo[1] + 1;
  cells_.assign(static_cast<std::size_t>(count), kUnknown);
  for (uint64_t l : leaves)
    cells_[Offset(static_cast<int64_t>(l & 0xffff), static_cast<int64_t>((l >> 16) & 0xffff), static_cast<int64_t>((l >> 32) & 0xffff))] =
        (l >> 48) ? kOccupied : kFree;
  valid_ = true;
}

}  // namespace craneguard::internal
