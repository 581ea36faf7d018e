#pragma once
/// @file
/// The live map a crane keeps of its working area (docs/perception.md): raw scan batches from any
/// scanner, filtered of the crane's own returns, merged into the observed-space grid, and the
/// environment the distance backends see rebuilt from it. The simulator's perception and the
/// collision server both keep theirs through this class, so a scan streamed to the server is
/// merged exactly as the simulator merges it.
///
/// The self-filter: a return within a link's covering radius plus `self_filter_padding` of the
/// link's sampled surface (posed where the link stands) is the crane's own; its beam becomes a
/// beam known free up to short of the crane (the space between the scanner and the crane is
/// observed free, the crane's surface is not an obstacle).
///
/// Not real-time (a merge allocates); one writer at a time.

#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "craneguard/environment/environment.h"
#include "craneguard/environment/environment_bound.h"
#include "craneguard/environment/observed_space.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/model/surface_sampler.h"

namespace craneguard {

struct LiveMapOptions {
  double resolution = 0.05;           ///< m, the cell, [0.02, 0.5]
  double self_filter_padding = 0.05;  ///< m beyond the links' covering radius, [0, 0.5]
  double map_max_range = 12.0;        ///< m: farther returns only carve free space up to it
  bool no_return_as_free = true;      ///< beams with no echo carve free space up to map_max_range
};

struct LiveMapCounts {
  std::size_t returns = 0;        ///< every return given to SelfFilter
  std::size_t self_filtered = 0;  ///< of them, the crane's own
};

class LiveMap {
 public:
  /// `link_clouds`: the crane's sampled links (null or empty ones are skipped). `noise`: the
  /// scanners' range error, carried into the environment's certified bound.
  /// @throws ArgumentError for a bad grid (see ObservedSpace).
  LiveMap(const Aabb& area_W, const LiveMapOptions& options, const std::vector<const LinkCloud*>& link_clouds, RangeNoise noise);
  ~LiveMap();
  LiveMap(const LiveMap&) = delete;
  LiveMap& operator=(const LiveMap&) = delete;

  /// Where every link stands (indexed by model link; links without a cloud are ignored): the
  /// self-filter's crane.
  void PoseCrane(const std::vector<Eigen::Isometry3d>& X_WL);
  /// Whether p is on the crane as last posed.
  bool OnCrane(const Eigen::Vector3d& p_W) const;
  /// The scan without the crane's own returns (those become known-free beams up to the crane).
  Scan SelfFilter(const Scan& raw);

  /// Declares free, until a scan sees it occupied, the space within `radius` of the posed
  /// links' samples (the links in `links`, model indices; empty: every link).
  void DeclareFreeAroundCrane(const std::vector<int>& links, double radius);

  /// Merges a self-filtered batch taken at `time_s` (the caller's clock) and rebuilds the
  /// environment. @throws LoadError when the map then holds nothing a link could touch.
  ObservedSpaceUpdate Merge(const Scan& filtered, double time_s);
  /// Rebuilds the environment from the map as it stands (after DeclareFree…, for instance).
  /// @throws LoadError as Merge.
  void Rebuild();

  const EnvironmentModel& environment() const { return environment_; }
  /// How many of the environment's points come first as observed occupied cells.
  std::size_t occupied_points() const { return occupied_points_; }
  const ObservedSpace& space() const { return space_; }
  ObservedSpace& space() { return space_; }
  const LiveMapCounts& counts() const { return counts_; }
  const LiveMapOptions& options() const { return options_; }

 private:
  struct CraneBody;
  LiveMapOptions options_;
  ObservedSpace space_;
  RangeNoise noise_;
  std::vector<std::shared_ptr<CraneBody>> bodies_;
  double keep_ = 0;  // the largest removal radius: a removed return's beam is free up to it short
  EnvironmentModel environment_;
  std::size_t occupied_points_ = 0;
  LiveMapCounts counts_;
};

}  // namespace craneguard
