#pragma once
/// @file
/// What the crane sees while it runs (docs/perception.md): the scene's fixed scanner, swept at the
/// start with the crane standing in its beams and then on in time, and lidars mounted on the
/// crane's links, fired in time as the crane moves. Every return goes through the self-filter against the
/// crane's own links, then into the live map (environment/observed_space.h), whose occupied and
/// unobserved-frontier cells are the environment the distance backends see: the crane may move
/// only through space observed free (or declared free).

#include <memory>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "craneguard/environment/environment.h"
#include "craneguard/environment/live_map.h"
#include "craneguard/environment/observed_space.h"
#include "craneguard/environment/ray_caster.h"
#include "craneguard/environment/spinning_lidar.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/surface_sampler.h"

namespace craneguard {

/// A lidar on one of the crane's links.
struct MountedLidar {
  std::string name;
  std::string link;                                        ///< the link it is bolted to
  Eigen::Isometry3d X_LS = Eigen::Isometry3d::Identity();  ///< its frame S on that link
  SpinningLidarConfig lidar;
};

/// The scenario's `perception:` section (docs/scenario.md lists every key with unit and range).
struct PerceptionParams {
  bool enabled = false;          ///< the section is present: the live map replaces the one-scan environment
  double resolution = 0.05;      ///< m, the live map's cell, [0.02, 0.5]
  /// m beyond the link clouds' covering radius: a return this close to a link is the crane's own,
  /// [0, 0.5]. It also bounds what the crane can see of things touching it.
  double self_filter_padding = 0.05;
  /// m: the space within this distance of the crane's links at the start is declared free (the
  /// start check of the site: the crane stands in clear space), [0, 2]. Beyond it, only what the
  /// scanners observe is free. It must exceed half the thickest link (the links' insides are
  /// never observed).
  double start_free = 0.3;
  double merge_period = 0.1;     ///< s between merges of the lidars' returns into the map, [0.01, 2]
  double map_max_range = 12.0;   ///< m: farther returns only carve free space up to it, (0, 200]
  bool no_return_as_free = true; ///< beams with no echo carve free space up to map_max_range
  /// The scene's fixed scanner sweeps on while the crane runs (`fixed_scanner: repeat`, the
  /// default), so it sees what moves and forgets where it was; `once`: its sweep at the start only.
  bool fixed_scanner_repeats = true;
  std::vector<MountedLidar> scanners;

  /// @throws LoadError naming `where` and the key when a value is outside its range.
  void Validate(const std::string& where) const;
  /// The live map's options these parameters give.
  LiveMapOptions MapOptions() const;
};

/// The range error the live map's environment carries: the worst of the scene's fixed scanner
/// and every crane-mounted lidar (sigma and quantum each).
RangeNoise PerceptionRangeNoise(const PerceptionParams& params, const Scene& scene);

/// The optional `perception:` section of a scenario file. @throws LoadError naming the key.
PerceptionParams LoadPerceptionParams(const std::string& yaml_file);

/// One cell shown as one kind over [from_s, to_s) of a run (the viewer's map filling over time).
/// Occupied and frontier cells are all kept; free and declared-free cells one in 27 (every third
/// cell along each axis), enough to show where free space is without listing all of it.
struct MapInterval {
  Eigen::Vector3f centre_W;
  CellKind kind;
  double from_s = 0;
  double to_s = std::numeric_limits<double>::infinity();  ///< infinity: to the end of the run
};

struct PerceptionStats {
  int merges = 0;
  std::size_t returns = 0;          ///< every return the scanners gave
  std::size_t self_filtered = 0;    ///< of them, the crane's own
  std::size_t beams_traced = 0;     ///< beams traced into the map (returns and no-return beams)
  std::size_t cells_crossed = 0;    ///< cell visits of those beams (the map's cost)
  std::vector<double> merge_seconds;  ///< per merge: map insertion and the environment cloud
  /// per merge: the distance backend taking the new environment (the rest of "batch to query-ready")
  std::vector<double> backend_update_seconds;
  ObservedSpaceCounts counts;       ///< the map after the last merge
};

class LivePerception {
 public:
  /// `link_clouds`: the collision world's sampled links (the self-filter's model of the crane).
  /// `q0`: every joint at the start. Takes the fixed scan and one revolution of every lidar at q0.
  /// @throws LoadError for a scanner on an unknown link, or when what is declared free (the
  ///         scene's declared_free, start_free) is not free in the true scene; ArgumentError for a bad grid.
  /// `start_free_links`: the links whose surroundings at q0 are declared free (those watched
  /// against the environment; the base and column stand on the ground).
  /// `keep_raw_batches`: keep each merge's scans as the scanners gave them, before the
  /// self-filter (raw_batch()), for a collision server that keeps its own map of them.
  /// `keep_history`: keep every cell's kinds over time (history(), the viewer's); a run nobody
  /// will view (a campaign's, a sweep's) skips that bookkeeping, the map is the same.
  LivePerception(const PerceptionParams& params, const RobotModel& model, const Scene& scene,
                 const std::vector<const LinkCloud*>& link_clouds, const std::vector<int>& start_free_links,
                 const Eigen::VectorXd& q0, bool keep_raw_batches = false, bool keep_history = true);

  /// Fires every lidar over [t0, t1) with the links moving from q_a (at t0) to q_b (at t1),
  /// linearly in joint space, and merges when a merge period has passed. True when the map
  /// changed (Environment() is new). The crane's links and the scene's moving bodies stand where
  /// they are at t1 for the interval (a control cycle: a walking person moves 16 mm in 10 ms).
  bool Advance(double t0, double t1, const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b);

  /// The environment from the map as it stands: occupied cells, then unobserved frontier cells
  /// (EnvironmentModel::unknown.shadow_cells counts those), with the grid's cell bound.
  const EnvironmentModel& Environment() const { return map_->environment(); }
  const ObservedSpace& map() const { return map_->space(); }
  /// With keep_raw_batches: the batches the last merge took, as the scanners gave them (the
  /// crane's own returns in them), one per map insertion: after the start, the fixed scanner's
  /// sweep and one revolution of each lidar; after each merge, what was fired since the previous
  /// one. raw_batch_time(): the time of that merge (0 for the start).
  const std::vector<Scan>& raw_batches() const { return raw_batches_; }
  double raw_batch_time() const { return raw_batch_time_; }
  const PerceptionStats& stats() const { return stats_; }
  /// Every cell's kinds over time since the start (see MapInterval); empty without keep_history.
  const std::vector<MapInterval>& history() const { return history_; }
  /// The caller's time to hand the new environment to its distance backend, for the stats.
  void RecordBackendUpdate(double seconds) { stats_.backend_update_seconds.push_back(seconds); }
  /// How many of the environment's points come first as observed occupied cells.
  std::size_t occupied_points() const { return map_->occupied_points(); }

 private:
  void CheckDeclaredFree(const Scene& scene, const std::string& key);
  void PoseLinks(const Eigen::VectorXd& q);
  void PoseMovers(double t);  // the scene's moving bodies where they are at t (occluders and targets)
  void Rebuild();
  void RecordHistory(double t);

  PerceptionParams params_;
  const RobotModel* model_;
  std::unique_ptr<LiveMap> map_;
  std::vector<int> mesh_links_;  // model link of each caster mesh
  std::vector<MovingBody> movers_;  // the scene's people, vehicles and stacks
  std::unique_ptr<RayCaster> caster_;
  std::vector<SpinningLidar> lidars_;
  std::unique_ptr<TiltingScanner> fixed_;  // the scene's scanner sweeping in time, when it repeats
  std::vector<int> lidar_link_;
  KinematicsData kin_, kin_t_;
  Scan pending_;
  bool keep_raw_ = false;
  bool keep_history_ = true;
  Scan raw_pending_;
  std::vector<Scan> raw_batches_;
  double raw_batch_time_ = 0;
  double next_merge_t_ = 0;
  PerceptionStats stats_;
  std::vector<MapInterval> history_;
  std::unordered_map<uint64_t, std::size_t> open_interval_;  // cell → its interval still open
};

}  // namespace craneguard
