#pragma once
/// @file
/// The environment the distance queries see: a filtered cloud and an OctoMap, built from a
/// simulated or real scan, and a live holder that merges new scans while queries keep using the
/// previous version.

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "craneguard/distance/distance_backend.h"
#include "craneguard/environment/environment_bound.h"
#include "craneguard/environment/occupancy_map.h"
#include "craneguard/environment/scene.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/environment/unknown_space.h"

namespace craneguard {

/// One immutable version of the environment.
struct EnvironmentModel {
  PointCloud cloud;                        ///< the points the point backends use; cloud.X_W_local places them in W
  /// When each point of `cloud` was last seen (s of the run; NaN: never, an unobserved point), for
  /// a live map; empty for a scan or a file, seen once before the start.
  std::vector<float> point_seen_s;
  /// In the cloud's local frame (W unless the cloud is georeferenced); may be null for clouds without origins
  std::shared_ptr<const octomap::OcTree> octree;
  Aabb bounds;                             ///< of `cloud`, in W
  uint64_t version = 0;                    ///< increases with every merge
  double built_at_s = 0;                   ///< steady-clock seconds when it was built (its age)
  std::vector<Eigen::Vector3d> sensor_origins_W;  ///< where the scans were taken from (for the shadow test)
  UnknownSpaceReport unknown;              ///< the unknown frontier: shadow (filled) and never observed
  /// How far the true surface the scanner saw may be from `cloud` (thinning, voxels, noise).
  EnvironmentBound bound;
  /// The working area the scans were cropped to, in W: outside it nothing is known, and the
  /// collision world makes its faces a wall (world/mapped_volume.h). Empty for a default-made
  /// model (no wall); the processing's working area for built and loaded ones (an unbounded one
  /// for files loaded with UnboundedArea(), which has no wall).
  Aabb mapped_volume_W;
};

/// Point counts through the pipeline, and the time it took. Every point that does not reach the
/// environment cloud is counted under the one reason it was removed for.
struct EnvironmentReport {
  std::size_t points_in_file = 0;        ///< file inputs: what the file declared (organized PCD: width×height)
  std::size_t dropped_non_finite = 0;    ///< file inputs: points with a NaN, infinite or beyond-±1e8 coordinate
  std::size_t raw_points = 0;            ///< finite points (a map: its occupied voxel centres)
  std::size_t outside_working_area = 0;  ///< cropped: outside the working area
  std::size_t in_working_area = 0;
  std::size_t self_filtered = 0;         ///< within the self-filter radius of the crane's own points
  std::size_t after_self_filter = 0;
  std::size_t outliers = 0;              ///< in the working area, removed by the isolated-return filter (processing.outlier_radius)
  std::size_t thinned = 0;               ///< removed by the minimum-spacing thinning (filtered-scan clouds)
  bool voxelized = false;                ///< the cloud is occupied voxel centres, not scan points
  std::size_t points = 0;                ///< in the environment cloud
  double map_resolution = 0;             ///< m, the OctoMap's leaf size (a loaded map's own); 0 without a map
  std::size_t shadow_points = 0;          ///< unknown cells behind observed surfaces, in the cloud as occupied
  std::size_t never_observed_cells = 0;   ///< unknown frontier cells nothing seen hides: left free, counted
  double seconds = 0;
};

/// The environment as the backends and the collision world take it: its cloud, map and bound,
/// under the name "environment" (its mapped volume goes to CollisionWorld::SetMappedVolume).
ObjectGeometry EnvironmentGeometry(const EnvironmentModel& m);

/// Which cloud the environment offers the backends.
enum class EnvironmentCloudSource {
  kFilteredScan,   ///< the scan, cropped, self-filtered and thinned (the paper's)
  kOccupiedVoxels, ///< occupied OctoMap voxel centres
  // Either way the unknown space the processing counts as occupied is added (unknown_space.h).
};

struct EnvironmentOptions {
  EnvironmentProcessing processing;
  EnvironmentCloudSource cloud_source = EnvironmentCloudSource::kFilteredScan;
  bool build_octomap = true;
  CloudReadOptions read;  ///< for file scans: the unit (0: the format's own)
  /// The range noise of scans that do not carry their own (real scans from files); simulated
  /// scans state theirs (Scan::range_noise).
  RangeNoise range_noise;
  /// For point cloud files: the crane's frame W in the file's frame F — where the crane's base
  /// stands in a georeferenced site (UTM easting, northing, height; the heading as yaw), a
  /// scenario's `environment.base_pose`. The file's points are placed in W by its inverse,
  /// composed in double with their local origin (ReexpressInW). Identity: the file is in W.
  /// Translation within ±1e8 m; an OctoMap file takes only the identity (its cells are aligned
  /// with its own frame).
  Eigen::Isometry3d X_FW = Eigen::Isometry3d::Identity();
};

/// The bound of an environment cloud made from `cloud_source` with these options (the voxel
/// resolution for occupied-voxel clouds) and scans of this range noise.
EnvironmentBound MakeEnvironmentBound(EnvironmentCloudSource cloud_source, const EnvironmentProcessing& processing,
                                      double voxel_resolution, const RangeNoise& noise);

/// Crops, self-filters (against `crane_points_W`, may be null), thins, and builds the OctoMap.
EnvironmentModel BuildEnvironment(const Scan& scan, const EnvironmentOptions& options, const PointCloud* crane_points_W,
                                  EnvironmentReport* report = nullptr);

/// A real scan from a file: PLY/PCD/XYZ and the other cloud formats ReadPointCloud reads
/// (points, with the same crop, self-filter against `crane_points_W` (may be null) and thinning
/// or voxelization; the OctoMap marks the points occupied, as the file has no sensor origins) or
/// .bt/.ot (the map at its own resolution, and its occupied voxel centres as the cloud). A cloud
/// file's points are in the frame F that options.X_FW relates to W. To keep every point, give an
/// unbounded working area (UnboundedArea()).
/// @throws LoadError naming the file, also when nothing is left after filtering.
EnvironmentModel LoadEnvironment(const std::string& path, const EnvironmentOptions& options, EnvironmentReport* report = nullptr,
                                 const PointCloud* crane_points_W = nullptr);

/// A working area that crops nothing (every finite point is inside).
Aabb UnboundedArea();

/// Holds the current environment. Readers take a snapshot (a shared pointer) and keep using it;
/// Merge builds the next version aside and swaps it in. Current() is lock-free.
class LiveEnvironment {
 public:
  LiveEnvironment(EnvironmentModel initial, EnvironmentOptions options);

  std::shared_ptr<const EnvironmentModel> Current() const { return std::atomic_load(&current_); }

  /// Merges a new scan (self-filtered against `crane_points_W`) into a copy of the current
  /// version and publishes it. Returns the seconds the rebuild took. Not real-time; one merge at
  /// a time (serialised internally).
  double Merge(const Scan& scan, const PointCloud* crane_points_W);

 private:
  EnvironmentOptions options_;
  std::shared_ptr<const EnvironmentModel> current_;
  std::vector<float> accumulated_;  // every filtered scan point so far, before thinning
  std::mutex merge_mutex_;
};

/// Seconds on the steady clock (the time base of EnvironmentModel::built_at_s).
double SteadySeconds();

}  // namespace craneguard
