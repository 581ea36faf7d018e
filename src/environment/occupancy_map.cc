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

void InsertScan(const Scan& scan, octomap::OcTree* tree, double max_range, const Aabb* limit, double no_return_range) {
  const Aabb everywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};
  const Aabb& box = limit && !limit->empty() ? *limit : everywhere;
  std::vector<std::vector<Eigen::Index>> lines(scan.origins_W.size());
  for (std::size_t i = 0; i < scan.line.size(); ++i) lines[static_cast<std::size_t>(scan.line[i])].push_back(static_cast<Eigen::Index>(i));
  std::vector<std::vector<std::size_t>> open_beams(scan.origins_W.size());
  if (no_return_range > 0)
    for (std::size_t i = 0; i < scan.no_return_line.size(); ++i) open_beams[static_cast<std::size_t>(scan.no_return_line[i])].push_back(i);
  octomap::KeyRay ray;
  for (std::size_t l = 0; l < lines.size(); ++l) {
    const Eigen::Vector3d& o = scan.origins_W[l];
    octomap::KeySet free_cells, occupied_cells;
    for (Eigen::Index i : lines[l]) {
      Eigen::Vector3d p = scan.points.points.col(i).cast<double>();
      bool hit = true;
      if (max_range > 0 && (p - o).norm() > max_range) {
        p = o + max_range * (p - o).normalized();
        hit = false;
      }
      hit = hit && box.Contains(p);
      Eigen::Vector3d a, b;
      if (ClipSegment(o, p, box, &a, &b) && tree->computeRayKeys(ToOcto(a), ToOcto(b), ray))
        free_cells.insert(ray.begin(), ray.end());
      if (hit) occupied_cells.insert(tree->coordToKey(ToOcto(p)));
    }
    for (std::size_t k : open_beams[l]) {
      const Eigen::Vector3d end = o + no_return_range * scan.no_return_dir_W[k].cast<double>();
      Eigen::Vector3d a, b;
      if (ClipSegment(o, end, box, &a, &b) && tree->computeRayKeys(ToOcto(a), ToOcto(b), ray))
        free_cells.insert(ray.begin(), ray.end());
    }
    for (const auto& k : free_cells)
      if (!occupied_cells.count(k)) tree->updateNode(k, false, true);
    for (const auto& k : occupied_cells) tree->updateNode(k, true, true);
  }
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
  const internal::KeySet unknown =
      conservative_unknown ? internal::FrontierKeys(tree, *window, budget - cells, source) : internal::KeySet{};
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
