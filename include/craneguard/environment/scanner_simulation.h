#pragma once
/// @file
/// A tilting 2D laser scanner simulated by ray casting (Embree) against triangle meshes.

#include <cstdint>
#include <memory>
#include <vector>

#include "craneguard/environment/environment_bound.h"
#include "craneguard/environment/scene.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// Every return of one sweep, with the sensor origin each was seen from (for OctoMap insertion).
struct Scan {
  PointCloud points;                      ///< in W
  std::vector<int32_t> line;              ///< per point: its scan line
  std::vector<Eigen::Vector3d> origins_W; ///< per scan line: the optical centre in W
  std::vector<double> encoder_angle;      ///< per scan line: the tilt encoder reading, rad
  std::size_t rays = 0;                   ///< beams cast, hit or not
  /// Beams with no echo within the maximum range (open sky): their unit directions in W and
  /// their scan line. The map may take them as free space up to a chosen range.
  std::vector<Eigen::Vector3f> no_return_dir_W;
  std::vector<int32_t> no_return_line;
  /// Optional, one per no-return beam: how far (m) that beam is known to have crossed free space
  /// (a return the self-filter removed: free up to the crane). Empty: the map's no-return range.
  std::vector<float> no_return_range_m;
  /// The range error of these returns (from the scanner's configuration; unknown when NaN).
  RangeNoise range_noise;

  /// Appends another scan (its lines after this one's).
  void Append(const Scan& other);
};

/// Casts one full tilting sweep: lines at tilt_start, tilt_start + tilt_step, … ≤ tilt_end; in
/// each, beams across the field of view at the angular resolution. Ranges get Gaussian noise,
/// are quantised to the range resolution, and are dropped outside [min_range, max_range].
/// Occlusion is real: a beam stops at the first surface it meets.
/// @throws ArgumentError when `world_W` has no triangles.
Scan SimulateScan(const TriangleMesh& world_W, const ScannerConfig& scanner);

class RayCaster;
/// The same sweep against a caster that may hold the crane's links at their poses: their returns
/// are in the scan (a real scanner reports them); the self-filter removes them.
Scan SimulateScan(const RayCaster& caster, const ScannerConfig& scanner);

/// The tilting scanner sweeping over and over while the crane runs: line k of sweep n is cast at
/// time n·sweep_period() + k / scan_rate_hz (each sweep from tilt_start to tilt_end, the
/// mechanism returning to tilt_start at once), so the fixed scanner sees what moves too. The same
/// lines, noise and defects as SimulateScan for the first sweep.
class TiltingScanner {
 public:
  explicit TiltingScanner(const ScannerConfig& scanner);
  ~TiltingScanner();
  TiltingScanner(TiltingScanner&&) noexcept;
  int lines_per_sweep() const;
  double sweep_period() const;  ///< s
  /// Casts every line whose time lies in [t0, t1) not cast yet, appending them to `out`; returns
  /// how many.
  int Fire(double t0, double t1, const RayCaster& caster, Scan* out);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace craneguard
