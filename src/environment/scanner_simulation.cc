#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/environment/scan_progress.h"

#include <cmath>
#include <limits>
#include <random>

#include "craneguard/common/error.h"
#include "craneguard/environment/ray_caster.h"

namespace craneguard {
void Scan::Append(const Scan& other) {
  // The joined returns are as noisy as the noisier part (unknown if either part's is).
  if (points.empty() && origins_W.empty()) {
    range_noise = other.range_noise;
  } else if (!other.points.empty()) {
    range_noise.sigma_m = std::max(range_noise.sigma_m, other.range_noise.sigma_m);
    if (std::isnan(other.range_noise.sigma_m)) range_noise.sigma_m = other.range_noise.sigma_m;
    range_noise.resolution_m = std::max(range_noise.resolution_m, other.range_noise.resolution_m);
  }
  const int32_t line0 = static_cast<int32_t>(origins_W.size());
  const Eigen::Index n0 = points.points.cols();
  points.points.conservativeResize(3, n0 + other.points.points.cols());
  points.points.rightCols(other.points.points.cols()) = other.points.points;
  for (int32_t l : other.line) line.push_back(l + line0);
  origins_W.insert(origins_W.end(), other.origins_W.begin(), other.origins_W.end());
  encoder_angle.insert(encoder_angle.end(), other.encoder_angle.begin(), other.encoder_angle.end());
  no_return_dir_W.insert(no_return_dir_W.end(), other.no_return_dir_W.begin(), other.no_return_dir_W.end());
  for (int32_t l : other.no_return_line) no_return_line.push_back(l + line0);
  // Per-beam free ranges stay aligned with the beams: a part without them takes +inf (the map's own limit).
  if (!no_return_range_m.empty() || !other.no_return_range_m.empty()) {
    no_return_range_m.resize(no_return_dir_W.size() - other.no_return_dir_W.size(), std::numeric_limits<float>::infinity());
    if (other.no_return_range_m.empty())
      no_return_range_m.resize(no_return_dir_W.size(), std::numeric_limits<float>::infinity());
    else
      no_return_range_m.insert(no_return_range_m.end(), other.no_return_range_m.begin(), other.no_return_range_m.end());
  }
  rays += other.rays;
}

namespace {
Scan SimulateTiltingScan(const RayCaster& caster, const ScannerConfig& s, const ScanLineCallback& on_line);
}  // namespace

Scan SimulateScan(const TriangleMesh& world_W, const ScannerConfig& s) { return SimulateScanWithProgress(world_W, s, {}); }

Scan SimulateScan(const RayCaster& caster, const ScannerConfig& s) { return SimulateTiltingScan(caster, s, {}); }

Scan SimulateScanWithProgress(const TriangleMesh& world_W, const ScannerConfig& s, const ScanLineCallback& on_line) {
  CG_THROW_UNLESS(!world_W.empty(), "the scene has no triangles to scan");
  const RayCaster caster(world_W);
  return SimulateTiltingScan(caster, s, on_line);
}

namespace {

Scan SimulateTiltingScan(const RayCaster& caster, const ScannerConfig& s, const ScanLineCallback& on_line) {
  std::mt19937_64 rng(s.seed);
  std::normal_distribution<double> noise(0.0, s.range_noise_sigma > 0 ? s.range_noise_sigma : 1.0);
  // Dropouts and outliers draw from their own stream, so a scan without them is the same scan as
  // before they existed, and turning one on does not reshuffle the range noise.
  std::mt19937_64 defect_rng(s.seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const bool defects = s.dropout_probability > 0 || s.outlier_probability > 0;
  const int beams = static_cast<int>(std::floor(s.field_of_view / s.angular_resolution + 1e-9)) + 1;
  const double first_beam = -0.5 * (beams - 1) * s.angular_resolution;
  const int lines = static_cast<int>(std::floor((s.tilt_end - s.tilt_start) / s.tilt_step() + 1e-9)) + 1;

  Scan scan;
  scan.range_noise.sigma_m = s.range_noise_sigma;
  scan.range_noise.resolution_m = s.range_resolution;
  std::vector<float> xyz;
  xyz.reserve(static_cast<std::size_t>(beams) * static_cast<std::size_t>(lines));
  for (int l = 0; l < lines; ++l) {
    const double phi = s.tilt_start + l * s.tilt_step();
    const Eigen::Matrix3d R_WT = s.X_WS.linear() * Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d p_WO = s.X_WS.translation() + R_WT * s.p_SO_tilted;
    const int32_t line_index = static_cast<int32_t>(scan.origins_W.size());
    scan.origins_W.push_back(p_WO);
    scan.encoder_angle.push_back(phi);
    for (int b = 0; b < beams; ++b) {
      const double theta = first_beam + b * s.angular_resolution;
      const Eigen::Vector3d dir_W = R_WT * Eigen::Vector3d(std::cos(theta), std::sin(theta), 0.0);
      ++scan.rays;
      const double hit = caster.Cast(p_WO, dir_W, s.max_range + 5 * s.range_noise_sigma).range;
      bool dropped = false;
      double spurious = -1.0;
      if (defects && std::isfinite(hit)) {
        const double roll = unit(defect_rng);
        if (roll < s.dropout_probability) dropped = true;
        else if (roll < s.dropout_probability + s.outlier_probability) spurious = s.min_range + unit(defect_rng) * std::max(0.0, hit - s.min_range);
      }
      if (!std::isfinite(hit) || dropped) {
        scan.no_return_dir_W.push_back(dir_W.cast<float>());
        scan.no_return_line.push_back(line_index);
        continue;
      }
      double range = hit + (s.range_noise_sigma > 0 ? noise(rng) : 0.0);
      if (spurious >= 0) range = spurious;
      if (s.range_resolution > 0) range = std::round(range / s.range_resolution) * s.range_resolution;
      if (range < s.min_range || range > s.max_range) continue;
      const Eigen::Vector3d p = p_WO + range * dir_W;
      xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      scan.line.push_back(line_index);
    }
    if (on_line) on_line(l + 1, lines);
  }
  scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return scan;
}

}  // namespace

}  // namespace craneguard
