#pragma once
// A flat index of an OctoMap whose leaves are all at the finest level (every map a scan builds,
// which prunes nothing): per cell of the leaves' key box, unknown, free or occupied, as
// tree.search(key) and isNodeOccupied would answer. The frontier and shadow searches ask
// millions of such questions; a 16-level pointer descent each was most of their time.

#include <cstdint>
#include <vector>

#include <octomap/OcTree.h>

namespace craneguard::internal {

class FinestLeafIndex {
 public:
  enum Cell : uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };

  /// Indexes the tree when every leaf is at its finest level and the leaves' key box holds at
  /// most `max_cells` cells; otherwise valid() is false and the caller searches the tree.
  explicit FinestLeafIndex(const octomap::OcTree& tree, int64_t max_cells = int64_t{1} << 27);

  bool valid() const { return valid_; }
  /// What the tree holds at the key: kUnknown outside the leaves' box.
  Cell At(int64_t x, int64_t y, int64_t z) const {
    if (x < lo_[0] || y < lo_[1] || z < lo_[2] || x > hi_[0] || y > hi_[1] || z > hi_[2]) return kUnknown;
    return static_cast<Cell>(cells_[Offset(x, y, z)]);
  }
  Cell At(const octomap::OcTreeKey& k) const { return At(k[0], k[1], k[2]); }
  /// The leaves' key box, inclusive (empty, lo > hi, for a tree without leaves).
  const int64_t* lo() const { return lo_; }
  const int64_t* hi() const { return hi_; }
  /// The cells in x-fastest order over the box (Offset gives a key's place).
  const std::vector<uint8_t>& cells() const { return cells_; }
  std::size_t Offset(int64_t x, int64_t y, int64_t z) const {
    return static_cast<std::size_t>(((z - lo_[2]) * ny_ + (y - lo_[1])) * nx_ + (x - lo_[0]));
  }

 private:
  bool valid_ = false;
  int64_t lo_[3] = {0, 0, 0}, hi_[3] = {-1, -1, -1};
  int64_t nx_ = 0, ny_ = 0;
  std::vector<uint8_t> cells_;
};

}  // namespace craneguard::internal
