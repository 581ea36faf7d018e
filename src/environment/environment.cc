#include "craneguard/environment/environment.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>
#include <filesystem>

#include "craneguard/common/error.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/io/cloud_io.h"
#include "io/local_origin.h"

namespace craneguard {
namespace {

// lone[i]: point i (one of `candidates`, the points not the crane's own) has fewer than
// outlier_min_neighbours other candidates within outlier_radius: a spurious echo in free air.
// All false when the filter is off.
std::vector<bool> IsolatedReturns(const PointCloud& points, const std::vector<bool>& candidates, const EnvironmentProcessing& p) {
  std::vector<bool> lone(points.size(), false);
  if (!(p.outlier_radius > 0)) return lone;
  const std::vector<bool> neighboured = HasNeighbours(SelectPoints(points, candidates), p.outlier_radius, p.outlier_min_neighbours);
  std::size_t k = 0;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (candidates[i]) lone[i] = !neighboured[k++];
  return lone;
}

// The scan without the crane's own returns (the OctoMap takes all of it: beams through the
// outside of the working area still carve free space), and that restricted to the working area
// (the points the environment cloud is made from).
struct FilteredScan {
  Scan without_crane;
  Scan in_area;
};

FilteredScan FilterScan(const Scan& scan, const EnvironmentProcessing& p, const PointCloud* crane_points_W,
                        EnvironmentReport* report) {
  std::vector<bool> far(scan.points.size(), true);
  if (crane_points_W && !crane_points_W->empty()) far = FartherThan(scan.points, *crane_points_W, p.self_filter_radius);
  const std::vector<bool> inside = InsideBox(scan.points, p.working_area);
  const std::vector<bool> lone = IsolatedReturns(scan.points, far, p);
  std::vector<bool> keep(scan.points.size()), seen(scan.points.size());
  for (std::size_t i = 0; i < keep.size(); ++i) {
    seen[i] = far[i] && !lone[i];
    keep[i] = inside[i] && seen[i];
  }
  if (report) {
    report->raw_points = scan.points.size();
    report->in_working_area = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), true));
    std::size_t after_self = 0, outliers = 0;
    for (std::size_t i = 0; i < keep.size(); ++i) {
      after_self += inside[i] && far[i];
      outliers += inside[i] && far[i] && lone[i];
    }
    report->after_self_filter = after_self;
    report->outliers = outliers;
    report->outside_working_area = report->raw_points - report->in_working_area;
    report->self_filtered = report->in_working_area - report->after_self_filter;
  }
  return {SelectPoints(scan, seen), SelectPoints(scan, keep)};
}

PointCloud CloudFromMap(const EnvironmentModel& m, const EnvironmentOptions& o) {
  return OccupiedVoxelCentres(*m.octree, o.processing.working_area, false);
}

// Adds the unknown space the processing counts as occupied to the cloud (every cloud source).
// The map and the cloud live in the cloud's local frame (W unless georeferenced); the working
// area and the sensor origins are in W, so they are brought into it first.
void AddUnknownSpace(EnvironmentModel* m, const EnvironmentOptions& o, EnvironmentReport* r, const std::string& source = "the scan's OctoMap") {
  if (!m->octree || o.processing.unknown_space == UnknownSpace::kOff) return;
  const Eigen::Isometry3d X_local_W = m->cloud.X_W_local.inverse();
  std::vector<Eigen::Vector3d> origins_local;
  origins_local.reserve(m->sensor_origins_W.size());
  for (const Eigen::Vector3d& p_WO : m->sensor_origins_W) origins_local.push_back(X_local_W * p_WO);
  const PointCloud extra = UnknownSpaceCentres(*m->octree, AreaInLocal(o.processing.working_area, m->cloud.X_W_local),
                                               origins_local, o.processing.unknown_space, &m->unknown, source);
  if (r) {
    r->shadow_points = m->unknown.shadow_cells;
    r->never_observed_cells = m->unknown.never_observed_cells;
  }
  if (extra.empty()) return;
  Eigen::Matrix3Xf all(3, m->cloud.points.cols() + extra.points.cols());
  all << m->cloud.points, extra.points;
  m->cloud.points = std::move(all);
}

}  // namespace

EnvironmentBound MakeEnvironmentBound(EnvironmentCloudSource cloud_source, const EnvironmentProcessing& processing,
                                      double voxel_resolution, const RangeNoise& noise) {
  EnvironmentBound b;
  b.noise = noise;
  if (cloud_source == EnvironmentCloudSource::kOccupiedVoxels) {
    // A return lies inside its occupied voxel: within the half-diagonal of the centre.
    b.voxel_m = 0.5 * std::sqrt(3.0) * voxel_resolution;
  } else {
    // ThinToMinSpacing drops a return only when a kept point is closer than the spacing.
    b.spacing_m = std::max(0.0, processing.min_spacing);
  }
  return b;
}

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

EnvironmentModel BuildEnvironment(const Scan& scan, const EnvironmentOptions& options, const PointCloud* crane_points_W,
                                  EnvironmentReport* report) {
  const double start = SteadySeconds();
  EnvironmentReport local;
  EnvironmentReport* r = report ? report : &local;
  const FilteredScan filtered = FilterScan(scan, options.processing, crane_points_W, r);
  EnvironmentModel m;
  m.sensor_origins_W = DistinctOrigins(scan.origins_W);
  if (options.build_octomap || options.cloud_source == EnvironmentCloudSource::kOccupiedVoxels) {
    // The map covers the working area: the region whose contents the crane must avoid.
    const Aabb limit = options.processing.working_area;
    m.octree = BuildOctoMap(filtered.without_crane, options.processing.octomap_resolution,
                            options.processing.octomap_max_range, &limit,
                            options.processing.no_return_as_free ? options.processing.octomap_max_range : 0.0);
  }
  m.cloud = options.cloud_source == EnvironmentCloudSource::kOccupiedVoxels
                ? CloudFromMap(m, options)
                : ThinToMinSpacing(filtered.in_area.points, options.processing.min_spacing);
  AddUnknownSpace(&m, options, r);
  m.bounds = BoundsInW(m.cloud);
  m.mapped_volume_W = options.processing.working_area;
  m.bound = MakeEnvironmentBound(options.cloud_source, options.processing, m.octree ? m.octree->getResolution() : 0.0,
                                 scan.range_noise);
  m.built_at_s = SteadySeconds();
  r->points = m.cloud.size();
  r->voxelized = options.cloud_source == EnvironmentCloudSource::kOccupiedVoxels;
  r->thinned = r->voxelized ? 0 : filtered.in_area.points.size() - m.cloud.size();
  r->map_resolution = m.octree ? m.octree->getResolution() : 0.0;
  r->seconds = m.built_at_s - start;
  return m;
}

Aabb UnboundedArea() { return UnboundedBox(); }

ObjectGeometry EnvironmentGeometry(const EnvironmentModel& m) {
  return ObjectGeometry{"environment", m.cloud, nullptr, m.octree, m.bound.Total()};
}

namespace {

// The file frame's pose a cloud is placed by: rigid, finite, within the coordinates a cloud file
// holds; a map's cells cannot be turned, so a map takes none.
void CheckFilePose(const Eigen::Isometry3d& X_FW, const std::string& path, bool is_map) {
  if (X_FW.matrix() == Eigen::Matrix4d::Identity()) return;
  if (is_map)
    throw LoadError(path, "an OctoMap file's cells are aligned with its own frame, so the crane's base pose cannot place it: "
                          "give the point cloud, or a map made in the crane's frame");
  const Eigen::Matrix3d R = X_FW.linear();
  const bool rigid = X_FW.matrix().allFinite() && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9 && R.determinant() > 0 &&
                     X_FW.matrix().row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 0.0);
  if (!rigid) throw ArgumentError("the crane's base pose for " + path + " is not a rigid motion (a rotation and a translation)");
  if (!(X_FW.translation().cwiseAbs().maxCoeff() <= internal::kMaxCoordinateMagnitude))
    throw ArgumentError("the crane's base pose for " + path + " lies beyond the ±1e8 m a cloud file's coordinates reach");
}

}  // namespace

EnvironmentModel LoadEnvironment(const std::string& path, const EnvironmentOptions& options, EnvironmentReport* report,
                                 const PointCloud* crane_points_W) {
  const double start = SteadySeconds();
  EnvironmentReport local;
  EnvironmentReport* r = report ? report : &local;
  *r = EnvironmentReport{};
  const EnvironmentProcessing& p = options.processing;
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  const bool is_map = ext == ".bt" || ext == ".ot";
  EnvironmentModel m;
  // A map's points are its occupied voxel centres (and, if conservative, the unseen frontier),
  // a file cloud's are its finite points; both then go through the same crop and self-filter.
  PointCloud raw;
  CheckFilePose(options.X_FW, path, is_map);
  if (is_map) {
    m.octree = LoadOctoMap(path);
    raw = OccupiedVoxelCentres(*m.octree, UnboundedArea(), false, path);
    r->points_in_file = raw.size();
  } else {
    CloudReadReport read;
    raw = ReadPointCloud(path, &read, options.read);
    r->points_in_file = read.points_in_file;
    r->dropped_non_finite = read.dropped_non_finite;
    // A georeferenced site's cloud placed in the crane's frame, in double (io/local_origin.h).
    internal::ReexpressInW(options.X_FW.inverse(), &raw);
    internal::CheckLocalExtent(path, raw);
  }
  r->raw_points = raw.size();
  const std::vector<bool> inside = InsideBox(raw, p.working_area);
  std::vector<bool> far(raw.size(), true);
  if (crane_points_W && !crane_points_W->empty()) far = FartherThan(raw, *crane_points_W, p.self_filter_radius);
  std::vector<bool> keep(raw.size());
  for (std::size_t i = 0; i < keep.size(); ++i) keep[i] = inside[i] && far[i];
  r->in_working_area = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), true));
  r->after_self_filter = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), true));
  r->outside_working_area = r->raw_points - r->in_working_area;
  r->self_filtered = r->in_working_area - r->after_self_filter;
  if (!is_map) {
    // Neighbours are counted among all the file's points but the crane's, as for a scan: a
    // point at the working area's edge keeps the neighbours the crop removes.
    const std::vector<bool> lone = IsolatedReturns(raw, far, p);
    for (std::size_t i = 0; i < keep.size(); ++i)
      if (keep[i] && lone[i]) {
        keep[i] = false;
        ++r->outliers;
      }
  }
  const PointCloud kept = SelectPoints(raw, keep);
  if (is_map) {
    m.cloud = kept;  // voxel centres already: nothing to thin
    r->voxelized = true;
    AddUnknownSpace(&m, options, r, path);  // a map file has no sensor origins: its whole frontier is shadow
  } else {
    r->voxelized = options.cloud_source == EnvironmentCloudSource::kOccupiedVoxels;
    // The map is built in the cloud's local frame (OctoMap's keys reach only ±2¹⁵ cells, far
    // short of georeferenced coordinates); cloud.X_W_local places both in W.
    if (options.build_octomap || r->voxelized) m.octree = OctoMapFromPoints(kept, p.octomap_resolution);
    if (r->voxelized) {
      PointCloud centres = OccupiedVoxelCentres(*m.octree, AreaInLocal(p.working_area, kept.X_W_local), false, path);
      centres.X_W_local = kept.X_W_local;
      m.cloud = SelectPoints(centres, InsideBox(centres, p.working_area));
    } else {
      m.cloud = ThinToMinSpacing(kept, p.min_spacing);
      r->thinned = kept.size() - m.cloud.size();
    }
  }
  if (m.cloud.empty()) {
    if (r->raw_points == 0) throw LoadError(path, is_map ? "the map has no occupied cells" : "the file holds no finite points");
    throw LoadError(path, "no points left: " + std::to_string(r->outside_working_area) + " of " +
                              std::to_string(r->raw_points) + " outside the working area, " +
                              std::to_string(r->self_filtered) + " self-filtered");
  }
  m.bounds = BoundsInW(m.cloud);
  m.mapped_volume_W = options.processing.working_area;
  // A file states no noise: the user's value (options.range_noise), unknown by default.
  m.bound = MakeEnvironmentBound(is_map || r->voxelized ? EnvironmentCloudSource::kOccupiedVoxels : EnvironmentCloudSource::kFilteredScan,
                                 options.processing, m.octree ? m.octree->getResolution() : 0.0, options.range_noise);
  m.built_at_s = SteadySeconds();
  r->points = m.cloud.size();
  r->map_resolution = m.octree ? m.octree->getResolution() : 0.0;
  r->seconds = m.built_at_s - start;
  return m;
}

LiveEnvironment::LiveEnvironment(EnvironmentModel initial, EnvironmentOptions options)
    : options_(std::move(options)), current_(std::make_shared<const EnvironmentModel>(std::move(initial))) {
  const auto& c = current_->cloud.points;
  accumulated_.assign(c.data(), c.data() + 3 * c.cols());
}

double LiveEnvironment::Merge(const Scan& scan, const PointCloud* crane_points_W) {
  std::lock_guard<std::mutex> lock(merge_mutex_);
  const double start = SteadySeconds();
  const std::shared_ptr<const EnvironmentModel> old = Current();
  auto next = std::make_shared<EnvironmentModel>();
  FilteredScan filtered = FilterScan(scan, options_.processing, crane_points_W, nullptr);
  // The scan is in W; a georeferenced environment keeps its points (and map) in its local frame.
  const Eigen::Isometry3d X_W_local = old->cloud.X_W_local;
  if (old->cloud.has_local_origin()) {
    Scan local = filtered.without_crane;
    local.points.points = (X_W_local.inverse() * local.points.points.cast<double>()).cast<float>();
    for (auto& o : local.origins_W) o = X_W_local.inverse() * o;
    for (auto& d : local.no_return_dir_W) d = (X_W_local.linear().transpose() * d.cast<double>()).cast<float>();
    filtered.without_crane = std::move(local);
    filtered.in_area.points.points = (X_W_local.inverse() * filtered.in_area.points.points.cast<double>()).cast<float>();
  }
  if (old->octree) {
    auto tree = std::make_shared<octomap::OcTree>(*old->octree);
    const Aabb limit = AreaInLocal(options_.processing.working_area, X_W_local);
    InsertScan(filtered.without_crane, tree.get(), options_.processing.octomap_max_range, &limit,
               options_.processing.no_return_as_free ? options_.processing.octomap_max_range : 0.0);
    next->octree = tree;
  }
  next->sensor_origins_W = old->sensor_origins_W;
  for (const auto& o : DistinctOrigins(scan.origins_W)) next->sensor_origins_W.push_back(o);
  next->sensor_origins_W = DistinctOrigins(next->sensor_origins_W);
  if (options_.cloud_source == EnvironmentCloudSource::kOccupiedVoxels && next->octree) {
    next->cloud = OccupiedVoxelCentres(*next->octree, AreaInLocal(options_.processing.working_area, X_W_local), false);
  } else {
    const auto& p = filtered.in_area.points.points;
    accumulated_.insert(accumulated_.end(), p.data(), p.data() + 3 * p.cols());
    PointCloud all;
    all.points = Eigen::Map<const Eigen::Matrix3Xf>(accumulated_.data(), 3, static_cast<Eigen::Index>(accumulated_.size() / 3));
    next->cloud = ThinToMinSpacing(all, options_.processing.min_spacing);
    // Only the thinned points are kept: thinning them with the next scan keeps the spacing, and
    // repeated merges of the same surfaces no longer grow the memory with every scan.
    const auto& t = next->cloud.points;
    accumulated_.assign(t.data(), t.data() + 3 * t.cols());
  }
  next->cloud.X_W_local = X_W_local;
  AddUnknownSpace(next.get(), options_, nullptr);
  next->bounds = BoundsInW(next->cloud);
  next->mapped_volume_W = options_.processing.working_area;  // what the new scan was cropped to
  {
    // The merged cloud is as noisy as the noisiest scan in it.
    RangeNoise noise = old->bound.noise;
    if (!scan.points.empty()) {
      noise.sigma_m = std::isnan(scan.range_noise.sigma_m) ? scan.range_noise.sigma_m : std::max(noise.sigma_m, scan.range_noise.sigma_m);
      noise.resolution_m = std::max(noise.resolution_m, scan.range_noise.resolution_m);
    }
    const bool voxels = options_.cloud_source == EnvironmentCloudSource::kOccupiedVoxels && next->octree;
    next->bound = MakeEnvironmentBound(voxels ? EnvironmentCloudSource::kOccupiedVoxels : EnvironmentCloudSource::kFilteredScan,
                                       options_.processing, next->octree ? next->octree->getResolution() : 0.0, noise);
  }
  next->version = old->version + 1;
  next->built_at_s = SteadySeconds();
  std::atomic_store(&current_, std::shared_ptr<const EnvironmentModel>(std::move(next)));
  return SteadySeconds() - start;
}

}  // namespace craneguard
