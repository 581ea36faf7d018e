#include "craneguard/environment/environment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "craneguard/common/error.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/io/cloud_io.h"

namespace craneguard {
namespace {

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
  std::vector<bool> keep(scan.points.size());
  for (std::size_t i = 0; i < keep.size(); ++i) keep[i] = inside[i] && far[i];
  if (report) {
    report->raw_points = scan.points.size();
    report->in_working_area = static_cast<std::size_t>(std::count(inside.begin(), inside.end(), true));
    report->after_self_filter = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), true));
  }
  return {SelectPoints(scan, far), SelectPoints(scan, keep)};
}

PointCloud CloudFromMap(const EnvironmentModel& m, const EnvironmentOptions& o) {
  return OccupiedVoxelCentres(*m.octree, o.processing.working_area, false);
}

// Adds the unknown space the processing counts as occupied to the cloud (every cloud source).
void AddUnknownSpace(EnvironmentModel* m, const EnvironmentOptions& o, EnvironmentReport* r) {
  if (!m->octree || o.processing.unknown_space == UnknownSpace::kOff) return;
  const PointCloud extra = UnknownSpaceCentres(*m->octree, o.processing.working_area, m->sensor_origins_W, o.processing.unknown_space, &m->unknown);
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
  m.bounds = Aabb::Of(m.cloud.points);
  m.bound = MakeEnvironmentBound(options.cloud_source, options.processing, m.octree ? m.octree->getResolution() : 0.0,
                                 scan.range_noise);
  m.built_at_s = SteadySeconds();
  r->points = m.cloud.size();
  r->seconds = m.built_at_s - start;
  return m;
}

EnvironmentModel LoadEnvironment(const std::string& path, const EnvironmentOptions& options, EnvironmentReport* report) {
  const double start = SteadySeconds();
  EnvironmentReport local;
  EnvironmentReport* r = report ? report : &local;
  const std::string ext = std::filesystem::path(path).extension().string();
  EnvironmentModel m;
  if (ext == ".bt" || ext == ".ot") {
    m.octree = LoadOctoMap(path);
    m.cloud = OccupiedVoxelCentres(*m.octree, options.processing.working_area, false);
    AddUnknownSpace(&m, options, r);  // a map file has no sensor origins: its whole frontier is shadow
    r->raw_points = r->in_working_area = r->after_self_filter = m.cloud.size();
  } else {
    CloudReadReport read;
    const PointCloud raw = ReadPointCloud(path, &read);
    r->raw_points = raw.size();
    const PointCloud cropped = SelectPoints(raw, InsideBox(raw, options.processing.working_area));
    r->in_working_area = r->after_self_filter = cropped.size();
    m.cloud = ThinToMinSpacing(cropped, options.processing.min_spacing);
    if (options.build_octomap) m.octree = OctoMapFromPoints(cropped, options.processing.octomap_resolution);
  }
  if (m.cloud.empty()) throw LoadError(path, "no points left inside the working area");
  m.bounds = Aabb::Of(m.cloud.points);
  // A file states no noise: the user's value (options.range_noise), unknown by default.
  m.bound = MakeEnvironmentBound(ext == ".bt" || ext == ".ot" ? EnvironmentCloudSource::kOccupiedVoxels
                                                               : EnvironmentCloudSource::kFilteredScan,
                                 options.processing, m.octree ? m.octree->getResolution() : 0.0, options.range_noise);
  m.built_at_s = SteadySeconds();
  r->points = m.cloud.size();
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
  const FilteredScan filtered = FilterScan(scan, options_.processing, crane_points_W, nullptr);
  if (old->octree) {
    auto tree = std::make_shared<octomap::OcTree>(*old->octree);
    const Aabb limit = options_.processing.working_area;
    InsertScan(filtered.without_crane, tree.get(), options_.processing.octomap_max_range, &limit,
               options_.processing.no_return_as_free ? options_.processing.octomap_max_range : 0.0);
    next->octree = tree;
  }
  next->sensor_origins_W = old->sensor_origins_W;
  for (const auto& o : DistinctOrigins(scan.origins_W)) next->sensor_origins_W.push_back(o);
  next->sensor_origins_W = DistinctOrigins(next->sensor_origins_W);
  if (options_.cloud_source == EnvironmentCloudSource::kOccupiedVoxels && next->octree) {
    next->cloud = CloudFromMap(*next, options_);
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
  AddUnknownSpace(next.get(), options_, nullptr);
  next->bounds = Aabb::Of(next->cloud.points);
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
