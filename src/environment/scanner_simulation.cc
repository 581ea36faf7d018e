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

// The scanner's random streams and its line geometry, shared by the one-sweep and the timed forms.
struct LineCaster {
  explicit LineCaster(const ScannerConfig& cfg)
      : s(cfg), rng(cfg.seed), noise(0.0, cfg.range_noise_sigma > 0 ? cfg.range_noise_sigma : 1.0), defect_rng(cfg.seed ^ 0x9e3779b97f4a7c15ULL) {
    beams = static_cast<int>(std::floor(s.field_of_view / s.angular_resolution + 1e-9)) + 1;
    first_beam = -0.5 * (beams - 1) * s.angular_resolution;
    lines = static_cast<int>(std::floor((s.tilt_end - s.tilt_start) / s.tilt_step() + 1e-9)) + 1;
  }

  // Casts line l of a sweep into `scan`, its points' coordinates into `xyz`.
  void Cast(const RayCaster& caster, int l, Scan* scan, std::vector<float>* xyz) {
    const bool defects = s.dropout_probability > 0 || s.outlier_probability > 0;
    const double phi = s.tilt_start + l * s.tilt_step();
    const Eigen::Matrix3d R_WT = s.X_WS.linear() * Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d p_WO = s.X_WS.translation() + R_WT * s.p_SO_tilted;
    const int32_t line_index = static_cast<int32_t>(scan->origins_W.size());
    scan->origins_W.push_back(p_WO);
    scan->encoder_angle.push_back(phi);
    for (int b = 0; b < beams; ++b) {
      const double theta = first_beam + b * s.angular_resolution;
      const Eigen::Vector3d dir_W = R_WT * Eigen::Vector3d(std::cos(theta), std::sin(theta), 0.0);
      ++scan->rays;
      const double hit = caster.Cast(p_WO, dir_W, s.max_range + 5 * s.range_noise_sigma).range;
      bool dropped = false;
      double spurious = -1.0;
      if (defects && std::isfinite(hit)) {
        const double roll = unit(defect_rng);
        if (roll < s.dropout_probability) dropped = true;
        else if (roll < s.dropout_probability + s.outlier_probability) spurious = s.min_range + unit(defect_rng) * std::max(0.0, hit - s.min_range);
      }
      if (!std::isfinite(hit) || dropped) {
        scan->no_return_dir_W.push_back(dir_W.cast<float>());
        scan->no_return_line.push_back(line_index);
        continue;
      }
      double range = hit + (s.range_noise_sigma > 0 ? noise(rng) : 0.0);
      if (spurious >= 0) range = spurious;
      if (s.range_resolution > 0) range = std::round(range / s.range_resolution) * s.range_resolution;
      if (range < s.min_range || range > s.max_range) continue;
      const Eigen::Vector3d p = p_WO + range * dir_W;
      xyz->insert(xyz->end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      scan->line.push_back(line_index);
    }
  }

  ScannerConfig s;
  std::mt19937_64 rng;
  std::normal_distribution<double> noise;
  // Defects draw from their own stream so switching them on leaves every other beam's noise as it was.
  std::mt19937_64 defect_rng;
  std::uniform_real_distribution<double> unit{0.0, 1.0};
  int beams = 0, lines = 0;
  double first_beam = 0;
};

Scan SimulateTiltingScan(const RayCaster& caster, const ScannerConfig& s, const ScanLineCallback& on_line) {
  LineCaster lc(s);
  Scan scan;
  scan.range_noise.sigma_m = s.range_noise_sigma;
  scan.range_noise.resolution_m = s.range_resolution;
  std::vector<float> xyz;
  xyz.reserve(static_cast<std::size_t>(lc.beams) * static_cast<std::size_t>(lc.lines));
  for (int l = 0; l < lc.lines; ++l) {
    lc.Cast(caster, l, &scan, &xyz);
    if (on_line) on_line(l + 1, lc.lines);
  }
  scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return scan;
}

}  // namespace

struct TiltingScanner::State {
  explicit State(const ScannerConfig& s) : lines(s) {}
  LineCaster lines;
  int64_t next = 0;  // the next line to cast, counted over every sweep
};

TiltingScanner::TiltingScanner(const ScannerConfig& scanner) : state_(std::make_unique<State>(scanner)) {}
TiltingScanner::~TiltingScanner() = default;
TiltingScanner::TiltingScanner(TiltingScanner&&) noexcept = default;
int TiltingScanner::lines_per_sweep() const { return state_->lines.lines; }
double TiltingScanner::sweep_period() const { return state_->lines.lines / state_->lines.s.scan_rate_hz; }

int TiltingScanner::Fire(double t0, double t1, const RayCaster& caster, Scan* out) {
  State& st = *state_;
  const double rate = st.lines.s.scan_rate_hz;
  // The line index at a time: line k is cast at k / rate (the sweeps follow one another).
  const auto first_at = [rate](double t) { return static_cast<int64_t>(std::ceil(t * rate - 1e-9)); };
  st.next = std::max(st.next, first_at(t0));
  const int64_t end = first_at(t1);
  if (st.next >= end) return 0;
  Scan batch;
  batch.range_noise.sigma_m = st.lines.s.range_noise_sigma;
  batch.range_noise.resolution_m = st.lines.s.range_resolution;
  std::vector<float> xyz;
  int cast = 0;
  for (; st.next < end; ++st.next, ++cast) st.lines.Cast(caster, static_cast<int>(st.next % st.lines.lines), &batch, &xyz);
  batch.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  out->Append(batch);
  return cast;
}

}  // namespace craneguard
