#include "craneguard/environment/cloud_filters.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "geometry/cloud_kd_tree.h"

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

using internal::CloudAdaptor;
using KdTree = internal::CloudKdTree;

struct CellHash {
  std::size_t operator()(const Eigen::Vector3i& c) const {
    return (static_cast<std::size_t>(c.x()) * 73856093u) ^ (static_cast<std::size_t>(c.y()) * 19349663u) ^
           (static_cast<std::size_t>(c.z()) * 83492791u);
  }
};

}  // namespace

std::vector<bool> InsideBox(const PointCloud& cloud, const Aabb& box) {
  std::vector<bool> keep(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) keep[i] = box.Contains(cloud.PointInW(static_cast<Eigen::Index>(i)));
  return keep;
}

Aabb BoundsInW(const PointCloud& cloud) {
  const Aabb local = Aabb::Of(cloud.points);
  if (local.empty() || !cloud.has_local_origin()) return local;
  return AreaInLocal(local, cloud.X_W_local.inverse());
}

Aabb AreaInLocal(const Aabb& area_W, const Eigen::Isometry3d& X_W_local) {
  if (area_W.empty() || !(area_W.min.array().isFinite().all() && area_W.max.array().isFinite().all())) {
    // An unbounded area stays unbounded (only a translation can keep its infinite faces exact).
    if (X_W_local.linear().isIdentity(0.0)) return {area_W.min - X_W_local.translation(), area_W.max - X_W_local.translation()};
    return area_W.empty() ? area_W : UnboundedBox();
  }
  const Eigen::Isometry3d X_local_W = X_W_local.inverse();
  Aabb out{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
           Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? area_W.max.x() : area_W.min.x(), (c & 2) ? area_W.max.y() : area_W.min.y(),
                                 (c & 4) ? area_W.max.z() : area_W.min.z());
    const Eigen::Vector3d p = X_local_W * corner;
    out.min = out.min.cwiseMin(p);
    out.max = out.max.cwiseMax(p);
  }
  return out;
}

Aabb UnboundedBox() {
  const double inf = std::numeric_limits<double>::infinity();
  return {Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf)};
}

std::vector<bool> FartherThan(const PointCloud& cloud, const PointCloud& other, double radius) {
  std::vector<bool> keep(cloud.size(), true);
  if (other.empty() || radius <= 0) return keep;
  if (cloud.X_W_local.matrix() != other.X_W_local.matrix()) {
    // Compare in other's frame: the two clouds' relative pose, applied in double.
    PointCloud in_other;
    in_other.X_W_local = other.X_W_local;
    in_other.points = ((other.X_W_local.inverse() * cloud.X_W_local) * cloud.points.cast<double>()).cast<float>();
    return FartherThan(in_other, other, radius);
  }
  CloudAdaptor adaptor{&other.points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const float r_sq = static_cast<float>(radius * radius);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    unsigned index;
    float d_sq;
    tree.knnSearch(cloud.points.col(static_cast<Eigen::Index>(i)).data(), 1, &index, &d_sq);
    keep[i] = d_sq > r_sq;
  }
  return keep;
}

std::vector<bool> HasNeighbours(const PointCloud& cloud, double radius, int min_neighbours) {
  std::vector<bool> keep(cloud.size(), true);
  if (radius <= 0 || min_neighbours <= 0 || cloud.empty()) return keep;
  CloudAdaptor adaptor{&cloud.points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  // The point itself is its own nearest, so its k-th neighbour is the (k + 1)-th nearest.
  const std::size_t k = static_cast<std::size_t>(min_neighbours) + 1;
  if (cloud.size() < k) return std::vector<bool>(cloud.size(), false);
  std::vector<unsigned> index(k);
  std::vector<float> d_sq(k);
  const float r_sq = static_cast<float>(radius * radius);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::size_t found = tree.knnSearch(cloud.points.col(static_cast<Eigen::Index>(i)).data(), k, index.data(), d_sq.data());
    keep[i] = found == k && d_sq[k - 1] <= r_sq;
  }
  return keep;
}

PointCloud SelectPoints(const PointCloud& cloud, const std::vector<bool>& keep) {
  CG_THROW_UNLESS(keep.size() == cloud.size(), "the keep mask has ", keep.size(), " entries for a cloud of ", cloud.size(), " points");
  PointCloud out;
  out.X_W_local = cloud.X_W_local;
  out.points.resize(3, static_cast<Eigen::Index>(std::count(keep.begin(), keep.end(), true)));
  Eigen::Index k = 0;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) out.points.col(k++) = cloud.points.col(static_cast<Eigen::Index>(i));
  return out;
}

Scan SelectPoints(const Scan& scan, const std::vector<bool>& keep) {
  Scan out;
  out.points = SelectPoints(scan.points, keep);
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) out.line.push_back(scan.line[i]);
  out.origins_W = scan.origins_W;
  out.encoder_angle = scan.encoder_angle;
  out.no_return_dir_W = scan.no_return_dir_W;
  out.no_return_line = scan.no_return_line;
  out.rays = scan.rays;
  return out;
}

PointCloud ThinToMinSpacing(const PointCloud& cloud, double spacing) {
  if (spacing <= 0) return cloud;
  // Hash grid of cell size = spacing: a kept neighbour closer than `spacing` lies in one of the
  // 27 cells around the point.
  std::unordered_map<Eigen::Vector3i, std::vector<Eigen::Index>, CellHash> grid;
  grid.reserve(cloud.size());
  std::vector<Eigen::Index> kept;
  const double s_sq = spacing * spacing;
  for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) {
    const Eigen::Vector3d p = cloud.points.col(i).cast<double>();
    const Eigen::Vector3i cell = (p / spacing).array().floor().cast<int>();
    bool near = false;
    for (int dx = -1; dx <= 1 && !near; ++dx)
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dz = -1; dz <= 1 && !near; ++dz) {
          const auto it = grid.find(cell + Eigen::Vector3i(dx, dy, dz));
          if (it == grid.end()) continue;
          for (Eigen::Index j : it->second)
            if ((cloud.points.col(j).cast<double>() - p).squaredNorm() < s_sq) { near = true; break; }
        }
    if (near) continue;
    grid[cell].push_back(i);
    kept.push_back(i);
  }
  PointCloud out;
  out.X_W_local = cloud.X_W_local;  // thinning is the same in any translated or rotated frame
  out.points.resize(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) out.points.col(static_cast<Eigen::Index>(k)) = cloud.points.col(kept[k]);
  return out;
}

}  // namespace craneguard
