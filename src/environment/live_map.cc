#include "craneguard/environment/live_map.h"

#include <algorithm>
#include <limits>

#include "craneguard/common/error.h"
#include "craneguard/environment/cloud_filters.h"
#include "geometry/cloud_kd_tree.h"

namespace craneguard {

// One link's sampled cloud in its own frame with a k-d tree, for the self-filter.
struct LiveMap::CraneBody {
  int link = -1;
  Eigen::Matrix3Xf points_L;
  internal::CloudAdaptor adaptor{&points_L};
  internal::CloudKdTree tree{3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)};
  Eigen::Vector3d centre_L = Eigen::Vector3d::Zero();
  double radius = 0;         // bounding sphere of the points about centre_L
  double filter_radius = 0;  // covering radius + padding
  // Where the link stands now (PoseCrane): most returns are far from most links, and the sphere
  // test in W rejects them without transforming the point.
  Eigen::Isometry3d X_WL = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_LW = Eigen::Isometry3d::Identity();
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();
  explicit CraneBody(const Eigen::Matrix3Xf& p) : points_L(p) {}
};

LiveMap::LiveMap(const Aabb& area_W, const LiveMapOptions& options, const std::vector<const LinkCloud*>& link_clouds, RangeNoise noise)
    : options_(options), space_(area_W, options.resolution), noise_(noise) {
  for (const LinkCloud* c : link_clouds) {
    if (!c || c->surface.cloud.empty()) continue;
    auto b = std::make_shared<CraneBody>(c->surface.cloud.points);
    b->tree.buildIndex();
    b->link = c->link;
    const Aabb box = Aabb::Of(b->points_L);
    b->centre_L = box.center();
    for (Eigen::Index i = 0; i < b->points_L.cols(); ++i)
      b->radius = std::max(b->radius, (b->points_L.col(i).cast<double>() - b->centre_L).norm());
    b->filter_radius = c->surface.covering_radius_m + options.self_filter_padding;
    keep_ = std::max(keep_, b->filter_radius);
    bodies_.push_back(std::move(b));
  }
}

LiveMap::~LiveMap() = default;

void LiveMap::PoseCrane(const std::vector<Eigen::Isometry3d>& X_WL) {
  for (const auto& b : bodies_) {
    if (b->link < 0 || static_cast<std::size_t>(b->link) >= X_WL.size()) continue;
    b->X_WL = X_WL[static_cast<std::size_t>(b->link)];
    b->X_LW = b->X_WL.inverse();
    b->centre_W = b->X_WL * b->centre_L;
  }
}

bool LiveMap::OnCrane(const Eigen::Vector3d& p_W) const {
  for (const auto& b : bodies_) {
    const double reach = b->radius + b->filter_radius;
    if ((p_W - b->centre_W).squaredNorm() > reach * reach) continue;
    const Eigen::Vector3f q = (b->X_LW * p_W).cast<float>();
    unsigned index;
    float d_sq;
    b->tree.knnSearch(q.data(), 1, &index, &d_sq);
    if (d_sq <= static_cast<float>(b->filter_radius * b->filter_radius)) return true;
  }
  return false;
}

Scan LiveMap::SelfFilter(const Scan& scan) {
  Scan out;
  out.origins_W = scan.origins_W;
  out.encoder_angle = scan.encoder_angle;
  out.rays = scan.rays;
  out.range_noise = scan.range_noise;
  out.no_return_dir_W = scan.no_return_dir_W;
  out.no_return_line = scan.no_return_line;
  out.no_return_range_m = scan.no_return_range_m;
  // A scan without per-beam ranges for its no-return beams: the map's range for each.
  out.no_return_range_m.resize(out.no_return_dir_W.size(), std::numeric_limits<float>::infinity());
  std::vector<float> xyz;
  xyz.reserve(3 * scan.points.size());
  for (Eigen::Index i = 0; i < scan.points.points.cols(); ++i) {
    const Eigen::Vector3d p = scan.points.PointInW(i);
    const int32_t line = scan.line[static_cast<std::size_t>(i)];
    ++counts_.returns;
    if (!OnCrane(p)) {
      xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      out.line.push_back(line);
      continue;
    }
    ++counts_.self_filtered;
    const Eigen::Vector3d o = scan.origins_W[static_cast<std::size_t>(line)];
    const double range = (p - o).norm();
    if (range > keep_ && range > 0) {
      out.no_return_dir_W.push_back(((p - o) / range).cast<float>());
      out.no_return_line.push_back(line);
      out.no_return_range_m.push_back(static_cast<float>(range - keep_));
    }
  }
  out.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return out;
}

void LiveMap::DeclareFreeAroundCrane(const std::vector<int>& links, double radius) {
  if (!(radius > 0)) return;
  for (const auto& b : bodies_) {
    if (!links.empty() && std::find(links.begin(), links.end(), b->link) == links.end()) continue;
    const Eigen::Matrix3Xd p = b->X_WL * b->points_L.cast<double>();
    space_.DeclareFreeNear(p, radius);
  }
}

ObservedSpaceUpdate LiveMap::Merge(const Scan& filtered, double time_s) {
  const ObservedSpaceUpdate u =
      space_.Insert(filtered, options_.map_max_range, options_.no_return_as_free ? options_.map_max_range : 0.0, time_s);
  Rebuild();
  return u;
}

void LiveMap::Rebuild() {
  const uint64_t version = environment_.version;
  EnvironmentModel m;
  m.cloud = space_.EnvironmentCloud(&occupied_points_);
  m.point_seen_s = space_.EnvironmentSeenTimes();
  if (m.cloud.empty()) throw LoadError("perception", "the live map holds nothing the crane could touch (no free space observed or declared)");
  m.bounds = BoundsInW(m.cloud);
  m.mapped_volume_W = space_.area();
  m.bound.voxel_m = space_.cell_half_diagonal();
  m.bound.noise = noise_;
  m.unknown.frontier_cells = m.cloud.size() - occupied_points_;
  m.unknown.shadow_cells = m.unknown.frontier_cells;
  m.version = version + 1;
  m.built_at_s = SteadySeconds();
  environment_ = std::move(m);
}

}  // namespace craneguard
