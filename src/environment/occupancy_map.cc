#include "craneguard/environment/occupancy_map.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>

#include <octomap/AbstractOcTree.h>

#include "common/input_file.h"
#include "common/number_text.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/io/cloud_io.h"
#include "environment/octomap_stream.h"
#include "environment/octree_keys.h"

namespace craneguard {

namespace {

// The part of the segment from a to b inside the box; false when it misses the box.
bool ClipSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Aabb& box, Eigen::Vector3d* a_out,
                 Eigen::Vector3d* b_out) {
  double t0 = 0, t1 = 1;
  if (!ClipSegmentToBox(a, b, box, &t0, &t1)) return false;
  *a_out = a + t0 * (b - a);
  *b_out = a + t1 * (b - a);
  return true;
}

octomap::point3d ToOcto(const Eigen::Vector3d& p) {
  return octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
}

}  // namespace

namespace {

// The scan line by line as the map takes it: free(ray) for the cells each beam crosses inside the
// box (returns, and no-return beams up to no_return_range), hit(key) for each return inside it,
// then end_line(). Returns false as soon as a callback does.
template <class Free, class Hit, class EndLine>
bool ForEachLine(const Scan& scan, const octomap::OcTree& tree, double max_range, const Aabb& box, double no_return_range, Free&& free,
                 Hit&& hit, EndLine&& end_line) {
  std::vector<std::vector<Eigen::Index>> lines(scan.origins_W.size());
  for (std::size_t i = 0; i < scan.line.size(); ++i) lines[static_cast<std::size_t>(scan.line[i])].push_back(static_cast<Eigen::Index>(i));
  std::vector<std::vector<std::size_t>> open_beams(scan.origins_W.size());
  if (no_return_range > 0)
    for (std::size_t i = 0; i < scan.no_return_line.size(); ++i) open_beams[static_cast<std::size_t>(scan.no_return_line[i])].push_back(i);
  octomap::KeyRay ray;
  for (std::size_t l = 0; l < lines.size(); ++l) {
    const Eigen::Vector3d& o = scan.origins_W[l];
    for (Eigen::Index i : lines[l]) {
      Eigen::Vector3d p = scan.points.points.col(i).cast<double>();
      bool is_hit = true;
      if (max_range > 0 && (p - o).norm() > max_range) {
        p = o + max_range * (p - o).normalized();
        is_hit = false;
      }
      is_hit = is_hit && box.Contains(p);
      Eigen::Vector3d a, b;
      if (ClipSegment(o, p, box, &a, &b) && tree.computeRayKeys(ToOcto(a), ToOcto(b), ray) && !free(ray)) return false;
      if (is_hit && !hit(tree.coordToKey(ToOcto(p)))) return false;
    }
    for (std::size_t k : open_beams[l]) {
      const Eigen::Vector3d end = o + no_return_range * scan.no_return_dir_W[k].cast<double>();
      Eigen::Vector3d a, b;
      if (ClipSegment(o, end, box, &a, &b) && tree.computeRayKeys(ToOcto(a), ToOcto(b), ray) && !free(ray)) return false;
    }
    end_line();
  }
  return true;
}

// Every update through the tree: per line, its crossed cells that it does not hit free, then its
// hit cells occupied (octomap::OcTree::insertPointCloud's rule).
void InsertScanThroughTree(const Scan& scan, octomap::OcTree* tree, double max_range, const Aabb& box, double no_return_range) {
  octomap::KeySet free_cells, occupied_cells;
  ForEachLine(
      scan, *tree, max_range, box, no_return_range,
      [&](const octomap::KeyRay& ray) {
        free_cells.insert(ray.begin(), ray.end());
        return true;
      },
      [&](const octomap::OcTreeKey& key) {
        occupied_cells.insert(key);
        return true;
      },
      [&] {
        for (const auto& k : free_cells)
          if (!occupied_cells.count(k)) tree->updateNode(k, false, true);
        for (const auto& k : occupied_cells) tree->updateNode(k, true, true);
        free_cells.clear();
        occupied_cells.clear();
      });
}

// Spreads the 16 bits of v to every third bit: a key's Morton code orders the cells as the tree
// nests them (x the lowest bit of each level's child index, z the highest).
uint64_t Spread3(uint64_t v) {
  v &= 0xffff;
  v = (v | v << 16) & 0x0000ff0000ffULL;
  v = (v | v << 8) & 0x00f00f00f00fULL;
  v = (v | v << 4) & 0x0c30c30c30c3ULL;
  v = (v | v << 2) & 0x249249249249ULL;
  return v;
}

// The same updates into a flat grid over the box's keys, then each touched cell made a leaf once
// with its final log-odds, in the tree's own nesting order. A leaf's value is the clamped sum of
// its updates in line order either way (OctoMap's early return at a clamp changes nothing), and
// the tree holds a leaf for exactly the cells some update touched: the same tree, without the
// two 16-level descents per update. False, with the tree untouched, when the tree is not empty,
// the box is too large for the grid or a key falls outside it.
bool InsertScanIntoEmptyTree(const Scan& scan, octomap::OcTree* tree, double max_range, const Aabb& box, double no_return_range) {
  constexpr int64_t kMaxCells = int64_t{1} << 24;
  if (tree->size() != 0 || tree->getTreeDepth() != 16 || scan.origins_W.size() >= (std::size_t{1} << 30)) return false;
  octomap::OcTreeKey key_min, key_max;
  if (!tree->coordToKeyChecked(ToOcto(box.min), key_min) || !tree->coordToKeyChecked(ToOcto(box.max), key_max)) return false;
  int64_t lo[3], n[3];
  int64_t count = 1;
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max<int64_t>(0, int64_t{key_min[a]} - 2);  // slack for the clipped ends' rounding
    n[a] = std::min<int64_t>(65535, int64_t{key_max[a]} + 2) - lo[a] + 1;
    count *= n[a];
  }
  if (count > kMaxCells) return false;
  const float hit_log = tree->getProbHitLog(), miss_log = tree->getProbMissLog();
  const float clamp_min = tree->getClampingThresMinLog(), clamp_max = tree->getClampingThresMaxLog();
  std::vector<float> value(static_cast<std::size_t>(count), 0.0f);
  // 2(l + 1) when line l crossed the cell, 2(l + 1) + 1 when it hit it; 0: never touched.
  std::vector<uint32_t> stamp(static_cast<std::size_t>(count), 0);
  std::vector<uint32_t> touched, line_free, line_hit;
  uint32_t crossed = 2;
  auto index = [&](const octomap::OcTreeKey& k, uint32_t* idx) {
    const int64_t x = k[0] - lo[0], y = k[1] - lo[1], z = k[2] - lo[2];
    if (x < 0 || y < 0 || z < 0 || x >= n[0] || y >= n[1] || z >= n[2]) return false;
    *idx = static_cast<uint32_t>((z * n[1] + y) * n[0] + x);
    return true;
  };
  auto update = [&](uint32_t idx, float delta) {  // OccupancyOcTreeBase::updateNodeLogOdds
    float v = value[idx] + delta;
    if (v < clamp_min) v = clamp_min;
    else if (v > clamp_max) v = clamp_max;
    value[idx] = v;
  };
  const bool complete = ForEachLine(
      scan, *tree, max_range, box, no_return_range,
      [&](const octomap::KeyRay& ray) {
        for (const octomap::OcTreeKey& k : ray) {
          uint32_t idx;
          if (!index(k, &idx)) return false;
          if (stamp[idx] >= crossed) continue;  // crossed or hit by this line already
          if (stamp[idx] == 0) touched.push_back(idx);
          stamp[idx] = crossed;
          line_free.push_back(idx);
        }
        return true;
      },
      [&](const octomap::OcTreeKey& k) {
        uint32_t idx;
        if (!index(k, &idx)) return false;
        if (stamp[idx] == crossed + 1) return true;
        if (stamp[idx] == 0) touched.push_back(idx);
        stamp[idx] = crossed + 1;
        line_hit.push_back(idx);
        return true;
      },
      [&] {
        for (uint32_t idx : line_free)
          if (stamp[idx] == crossed) update(idx, miss_log);
        for (uint32_t idx : line_hit) update(idx, hit_log);
        line_free.clear();
        line_hit.clear();
        crossed += 2;
      });
  if (!complete) return false;
  if (touched.empty()) return true;
  std::vector<std::pair<uint64_t, uint32_t>> leaves;  // Morton code of the key, cell
  leaves.reserve(touched.size());
  for (uint32_t idx : touched) {
    const uint64_t x = lo[0] + idx % n[0], y = lo[1] + (idx / n[0]) % n[1], z = lo[2] + idx / (n[0] * n[1]);
    leaves.emplace_back(Spread3(x) | Spread3(y) << 1 | Spread3(z) << 2, idx);
  }
  std::sort(leaves.begin(), leaves.end());
  auto key_of = [](uint64_t m) {
    octomap::OcTreeKey k;
    for (int a = 0; a < 3; ++a) {
      uint64_t v = 0;
      for (int b = 0; b < 16; ++b) v |= ((m >> (3 * b + a)) & 1) << b;
      k[a] = static_cast<octomap::key_type>(v);
    }
    return k;
  };
  tree->setNodeValue(key_of(leaves.front().first), value[leaves.front().second], true);  // makes the root
  octomap::OcTreeNode* path[17];
  path[0] = tree->getRoot();
  uint64_t previous = leaves.front().first;
  int from = 0;  // the depth of the deepest node the previous leaf shares with this one
  for (const auto& [m, idx] : leaves) {
    if (m != previous) from = 15 - (63 - __builtin_clzll(m ^ previous)) / 3;
    for (int d = from; d < 16; ++d) {
      const unsigned pos = static_cast<unsigned>((m >> (3 * (15 - d))) & 7);
      path[d + 1] = tree->nodeChildExists(path[d], pos) ? tree->getNodeChild(path[d], pos) : tree->createNodeChild(path[d], pos);
    }
    path[16]->setLogOdds(value[idx]);
    previous = m;
  }
  return true;
}

}  // namespace

void InsertScan(const Scan& scan, octomap::OcTree* tree, double max_range, const Aabb* limit, double no_return_range) {
  const Aabb everywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};
  const Aabb& box = limit && !limit->empty() ? *limit : everywhere;
  if (!InsertScanIntoEmptyTree(scan, tree, max_range, box, no_return_range)) InsertScanThroughTree(scan, tree, max_range, box, no_return_range);
  tree->updateInnerOccupancy();
}

std::shared_ptr<octomap::OcTree> BuildOctoMap(const Scan& scan, double resolution, double max_range, const Aabb* limit,
                                              double no_return_range) {
  CG_THROW_UNLESS(resolution > 0, "the OctoMap resolution must be > 0 m, got ", resolution);
  auto tree = std::make_shared<octomap::OcTree>(resolution);
  InsertScan(scan, tree.get(), max_range, limit, no_return_range);
  return tree;
}

std::shared_ptr<octomap::OcTree> OctoMapFromPoints(const PointCloud& cloud, double resolution) {
  CG_THROW_UNLESS(resolution >= kMinOctoMapResolution_m && resolution <= kMaxOctoMapResolution_m, "the OctoMap resolution must be in [",
                  kMinOctoMapResolution_m, ", ", kMaxOctoMapResolution_m, "] m, got ", resolution);
  auto tree = std::make_shared<octomap::OcTree>(resolution);
  for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) {
    const octomap::point3d p(cloud.points(0, i), cloud.points(1, i), cloud.points(2, i));
    // A point the tree's 2^16 keys a side cannot hold was dropped in silence (at 5 mm the map
    // reaches 164 m from its origin).
    octomap::OcTreeKey key;
    if (!tree->coordToKeyChecked(p, key))
      throw ArgumentError("the point (" + internal::NumberText(p.x()) + ", " + internal::NumberText(p.y()) + ", " + internal::NumberText(p.z()) +
                          ") m lies beyond the " + internal::NumberText(resolution * 32768) + " m an OctoMap of resolution " +
                          internal::NumberText(resolution) + " m reaches from its origin: use a coarser resolution");
    tree->updateNode(key, true, true);
  }
  tree->updateInnerOccupancy();
  return tree;
}

void SaveOctoMap(const octomap::OcTree& tree, const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext != ".bt" && ext != ".ot") throw LoadError(path, "unknown OctoMap extension '" + ext + "' (expected .bt or .ot)");
  AtomicOutput file(path);
  const bool ok = ext == ".bt" ? tree.writeBinaryConst(file.stream()) : tree.write(file.stream());
  if (!ok) throw LoadError(path, "cannot write the OctoMap");
  file.Commit();
}

namespace {

// OctoMap takes any resolution a file gives; ours must be one a crane's map can have.
void CheckResolution(const std::string& path, const octomap::OcTree& tree) {
  const double res = tree.getResolution();
  if (!(res >= kMinOctoMapResolution_m && res <= kMaxOctoMapResolution_m))
    throw LoadError(path, "its resolution " + internal::NumberText(res) + " m is outside " +
                              internal::NumberText(kMinOctoMapResolution_m) + " .. " + internal::NumberText(kMaxOctoMapResolution_m) + " m");
}

}  // namespace

std::shared_ptr<octomap::OcTree> LoadOctoMap(const std::string& path) {
  return internal::LoadOctoMapFile(internal::InputFile::Open(path, internal::kMaxOctoMapBytes, "an OctoMap file"));
}

// The walk and the library's reader both read the descriptor the input gate checked.
std::shared_ptr<octomap::OcTree> internal::LoadOctoMapFile(const InputFile& file) {
  const std::string& path = file.path();
  const std::string ext = std::filesystem::path(path).extension().string();
  internal::InputStream in(file);
  std::string first;
  std::getline(in, first);
  in.seekg(0);
  if (ext == ".bt") {
    if (first.rfind("# Octomap OcTree binary file", 0) != 0) throw LoadError(path, "not an OctoMap binary (.bt) file");
    internal::CheckOctoMapStream(in, internal::OctoMapEncoding::kBinary, path);
    auto tree = std::make_shared<octomap::OcTree>(0.1);
    if (!tree->readBinary(in)) throw LoadError(path, "malformed or truncated OctoMap binary file");
    CheckResolution(path, *tree);
    return tree;
  }
  if (ext == ".ot") {
    if (first.rfind("# Octomap OcTree file", 0) != 0) throw LoadError(path, "not an OctoMap (.ot) file");
    internal::CheckOctoMapStream(in, internal::OctoMapEncoding::kFull, path);
    std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(in));
    auto* oc = dynamic_cast<octomap::OcTree*>(tree.get());
    if (!oc) throw LoadError(path, "malformed, truncated or not an OcTree (only OcTree maps are supported)");
    tree.release();
    std::shared_ptr<octomap::OcTree> map(oc);
    CheckResolution(path, *map);
    return map;
  }
  throw LoadError(path, "unknown OctoMap extension '" + ext + "' (expected .bt or .ot)");
}

CellState CellAt(const octomap::OcTree& tree, const Eigen::Vector3d& p_W) {
  const octomap::OcTreeNode* node = tree.search(p_W.x(), p_W.y(), p_W.z());
  if (!node) return CellState::kUnknown;
  return tree.isNodeOccupied(node) ? CellState::kOccupied : CellState::kFree;
}

PointCloud OccupiedVoxelCentres(const octomap::OcTree& tree, const Aabb& area, bool conservative_unknown,
                                const std::string& source, std::size_t max_cells) {
  const std::optional<internal::MapWindow> window = internal::WindowOf(tree, area);
  if (!window) return {};
  if (max_cells == 0 || max_cells > kMaxCloudPoints) max_cells = kMaxCloudPoints;
  // A pruned occupied leaf stands for span³ cells (2^45 in a file that says so): count the cells
  // inside the area first, so a map too large to expand is an error, not a hang.
  const auto budget = static_cast<int64_t>(max_cells);
  int64_t cells = 0;
  for (auto it = tree.begin_leafs_bbx(window->lo, window->hi), end = tree.end_leafs_bbx(); it != end; ++it) {
    if (tree.isNodeOccupied(*it)) cells += internal::LeafKeys(tree, it).Intersection(window->keys).Count();
    if (cells > budget)
      throw LoadError(source, "its occupied voxels inside the area expand to more than " + std::to_string(max_cells) +
                                  " cells at its resolution of " + internal::NumberText(tree.getResolution()) +
                                  " m (crop the area or coarsen the map)");
  }
  internal::SortedKeys unknown;
  if (conservative_unknown) {
    const internal::FinestLeafIndex index(tree);
    unknown = internal::FrontierKeys(tree, *window, budget - cells, source, &index);
  }
  std::vector<float> xyz;
  xyz.reserve(3 * (static_cast<std::size_t>(cells) + unknown.size()));
  auto add = [&](const octomap::point3d& c) {
    if (!area.Contains(Eigen::Vector3d(c.x(), c.y(), c.z()))) return;
    xyz.insert(xyz.end(), {c.x(), c.y(), c.z()});
  };
  for (auto it = tree.begin_leafs_bbx(window->lo, window->hi), end = tree.end_leafs_bbx(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    internal::ForEachKey(internal::LeafKeys(tree, it).Intersection(window->keys),
                         [&](const octomap::OcTreeKey& key) { add(tree.keyToCoord(key)); });
  }
  for (const auto& k : unknown) add(tree.keyToCoord(k));
  PointCloud cloud;
  cloud.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return cloud;
}

}  // namespace craneguard
