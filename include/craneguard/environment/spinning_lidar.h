#pragma once
/// @file
/// A spinning multi-beam lidar simulated while the crane moves (docs/perception.md).
///
/// Frame S: z the rotation axis, x the direction of azimuth 0, y = z × x. Each firing is a column
/// of `beams` lasers at evenly spaced elevations; the head turns by `azimuth_step` between
/// firings at `rotation_rate_hz` revolutions a second, so every column has its own time and is
/// cast from the sensor's pose at that time (motion distortion, as on a real unit). The defaults
/// are a 16-beam unit of the Velodyne VLP-16 (Puck) class, from its data sheet: 16 channels over
/// a 30° vertical field of view (−15° … +15°, 2° apart), 360° horizontal, 5–20 Hz with a 0.1–0.4°
/// horizontal resolution (0.2° at the default 10 Hz), range up to 100 m, typical accuracy ±3 cm
/// (taken as 3σ: σ = 0.01 m).

#include <cstdint>
#include <functional>
#include <random>

#include <Eigen/Geometry>

#include "craneguard/environment/ray_caster.h"
#include "craneguard/environment/scanner_simulation.h"

namespace craneguard {

struct SpinningLidarConfig {
  int beams = 16;                               ///< lasers per column, [1, 256]
  double elevation_min = -15.0 * M_PI / 180;    ///< rad, lowest beam above S's x-y plane, [-π/2, π/2]
  double elevation_max = 15.0 * M_PI / 180;     ///< rad, highest beam, ≥ elevation_min
  double rotation_rate_hz = 10.0;               ///< revolutions per second, [1, 50]
  double azimuth_step = 0.2 * M_PI / 180;       ///< rad between firings, [0.01°, 10°]
  double min_range = 0.5;                       ///< m; closer returns are dropped
  double max_range = 100.0;                     ///< m
  double range_noise_sigma = 0.01;              ///< m, Gaussian (the data sheet's ±3 cm as 3σ)
  double range_resolution = 0.002;              ///< m, quantum of the reported range
  double dropout_probability = 0.0;             ///< [0, 0.5]: a beam that would hit gives no echo
  uint64_t seed = 1;

  /// Seconds between two firings.
  double firing_period() const { return azimuth_step / (2 * M_PI * rotation_rate_hz); }
  /// Firings in one revolution.
  int columns_per_revolution() const;
};

/// The sensor's pose in W at a time (the mount link's pose at that time times the mount).
using SensorPoseAt = std::function<Eigen::Isometry3d(double t)>;

/// Fires the columns of one lidar in time order.
class SpinningLidar {
 public:
  /// @throws ArgumentError naming the key for a value outside its range.
  explicit SpinningLidar(const SpinningLidarConfig& config);

  /// Casts every column whose firing time lies in [t0, t1) from the pose at its time, appending
  /// one scan line per column (its origin the optical centre then) to `out`. Beams with no echo
  /// become no-return beams. Returns the columns fired.
  int Fire(double t0, double t1, const SensorPoseAt& X_WS_at, const RayCaster& caster, Scan* out);

  const SpinningLidarConfig& config() const { return config_; }

 private:
  SpinningLidarConfig config_;
  int64_t next_column_ = 0;  // the next firing's number since t = 0
  std::mt19937_64 rng_, defect_rng_;
  std::normal_distribution<double> noise_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
};

}  // namespace craneguard
