#include "craneguard/environment/spinning_lidar.h"

#include <cmath>
#include <limits>
#include <string>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

void Require(bool ok, const char* key, const std::string& range) {
  if (!ok) throw ArgumentError(std::string("spinning lidar: ") + key + " must be " + range);
}

}  // namespace

int SpinningLidarConfig::columns_per_revolution() const {
  return static_cast<int>(std::lround(2 * M_PI / azimuth_step));
}

SpinningLidar::SpinningLidar(const SpinningLidarConfig& c)
    : config_(c), rng_(c.seed), defect_rng_(c.seed ^ 0x9e3779b97f4a7c15ULL), noise_(0.0, c.range_noise_sigma > 0 ? c.range_noise_sigma : 1.0) {
  Require(c.beams >= 1 && c.beams <= 256, "beams", "in [1, 256]");
  Require(c.elevation_min >= -M_PI / 2 && c.elevation_max <= M_PI / 2 && c.elevation_min <= c.elevation_max, "elevation_deg",
          "within [-90, 90] deg, min ≤ max");
  Require(c.rotation_rate_hz >= 1 && c.rotation_rate_hz <= 50, "rotation_rate_hz", "in [1, 50]");
  Require(c.azimuth_step >= 0.01 * M_PI / 180 && c.azimuth_step <= 10 * M_PI / 180, "azimuth_step_deg", "in [0.01, 10] deg");
  Require(c.min_range >= 0 && c.max_range > c.min_range && c.max_range <= 1000, "min_range/max_range", "0 ≤ min < max ≤ 1000 m");
  Require(c.range_noise_sigma >= 0 && c.range_noise_sigma <= 1, "range_noise_sigma", "in [0, 1] m");
  Require(c.range_resolution >= 0 && c.range_resolution <= 1, "range_resolution", "in [0, 1] m");
  Require(c.dropout_probability >= 0 && c.dropout_probability <= 0.5, "dropout_probability", "in [0, 0.5]");
}

int SpinningLidar::Fire(double t0, double t1, const SensorPoseAt& X_WS_at, const RayCaster& caster, Scan* out) {
  const SpinningLidarConfig& c = config_;
  const double period = c.firing_period();
  const int per_rev = c.columns_per_revolution();
  if (out->points.empty() && out->origins_W.empty()) {
    out->range_noise.sigma_m = c.range_noise_sigma;
    out->range_noise.resolution_m = c.range_resolution;
  }
  // The first firing at or after t0 (firings are at n·period).
  const int64_t first = static_cast<int64_t>(std::ceil(t0 / period - 1e-9));
  if (next_column_ < first) next_column_ = first;
  std::vector<float> xyz;
  int fired = 0;
  for (; static_cast<double>(next_column_) * period < t1; ++next_column_, ++fired) {
    const double t = static_cast<double>(next_column_) * period;
    const double azimuth = static_cast<double>(next_column_ % per_rev) * c.azimuth_step;
    const Eigen::Isometry3d X_WS = X_WS_at(t);
    const Eigen::Vector3d p_WO = X_WS.translation();
    const auto line = static_cast<int32_t>(out->origins_W.size());
    out->origins_W.push_back(p_WO);
    out->encoder_angle.push_back(azimuth);
    for (int b = 0; b < c.beams; ++b) {
      const double elevation =
          c.beams == 1 ? c.elevation_min : c.elevation_min + (c.elevation_max - c.elevation_min) * b / (c.beams - 1);
      const Eigen::Vector3d dir_S(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                  std::sin(elevation));
      const Eigen::Vector3d dir_W = X_WS.linear() * dir_S;
      ++out->rays;
      const RayHit hit = caster.Cast(p_WO, dir_W, c.max_range + 5 * c.range_noise_sigma);
      const bool dropped = hit.hit() && c.dropout_probability > 0 && unit_(defect_rng_) < c.dropout_probability;
      if (!hit.hit() || dropped) {
        out->no_return_dir_W.push_back(dir_W.cast<float>());
        out->no_return_line.push_back(line);
        if (!out->no_return_range_m.empty()) out->no_return_range_m.push_back(std::numeric_limits<float>::infinity());
        continue;
      }
      double range = hit.range + (c.range_noise_sigma > 0 ? noise_(rng_) : 0.0);
      if (c.range_resolution > 0) range = std::round(range / c.range_resolution) * c.range_resolution;
      if (range < c.min_range || range > c.max_range) continue;
      const Eigen::Vector3d p = p_WO + range * dir_W;
      xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      out->line.push_back(line);
    }
  }
  if (!xyz.empty()) {
    const Eigen::Index n0 = out->points.points.cols(), n = static_cast<Eigen::Index>(xyz.size() / 3);
    out->points.points.conservativeResize(3, n0 + n);
    out->points.points.rightCols(n) = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, n);
  }
  return fired;
}

}  // namespace craneguard
