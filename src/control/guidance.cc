#include "craneguard/control/guidance.h"

#include <algorithm>
#include <cmath>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard {

void GuidanceParams::Validate(const std::string& where) const {
  auto check = [&](const char* key, double v, double lo, double hi) {
    if (!(v >= lo && v <= hi))
      throw LoadError(where + "." + key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
  };
  check("stall_window", stall_window, 0.5, 60);
  check("stall_progress", stall_progress, 0.001, 1);
  check("corridor", corridor, 0, 5);
  check("over_clearance", over_clearance, 0, 5);
  check("via_tolerance", via_tolerance, 0.01, 1);
  check("max_plans", max_plans, 0, 10);
}

GuidanceParams LoadGuidanceParams(const std::string& yaml_file) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  GuidanceParams p;
  if (!root.Has("guidance")) return p;
  const auto r = root.Child("guidance");
  r.CheckKeys({"enabled", "stall_window", "stall_progress", "corridor", "over_clearance", "via_tolerance", "max_plans"});
  p.enabled = r.Bool("enabled", p.enabled);
  p.stall_window = r.Double("stall_window", p.stall_window, 0.5, 60, "s");
  p.stall_progress = r.Double("stall_progress", p.stall_progress, 0.001, 1, "m");
  p.corridor = r.Double("corridor", p.corridor, 0, 5, "m");
  p.over_clearance = r.Double("over_clearance", p.over_clearance, 0, 5, "m");
  p.via_tolerance = r.Double("via_tolerance", p.via_tolerance, 0.01, 1, "m");
  p.max_plans = r.Int("max_plans", p.max_plans, 0, 10);
  return p;
}

Guidance::Guidance(const GuidanceParams& params, Eigen::Matrix3Xd points_W, double load_drop, double control_period,
                   double mapped_top_z)
    : params_(params), points_W_(std::move(points_W)), load_drop_(load_drop), mapped_top_z_(mapped_top_z) {
  CG_THROW_UNLESS(!std::isnan(mapped_top_z), "guidance: the mapped volume's top must not be NaN");
  params_.Validate("guidance");
  CG_THROW_UNLESS(std::isfinite(load_drop) && load_drop >= 0, "guidance: load drop must be finite and ≥ 0, got ", load_drop);
  CG_THROW_UNLESS(control_period > 0, "guidance: control period must be > 0");
  const auto cycles = static_cast<std::size_t>(std::ceil(params_.stall_window / control_period));
  ring_.assign(std::max<std::size_t>(cycles, 2), Sample{Eigen::Vector3d::Zero(), 0.0, 0.0});
  targets_.reserve(3);
  targets_.push_back(Eigen::Vector3d::Zero());
}

void Guidance::Start(const Eigen::Vector3d& goal, int goal_index) {
  targets_.assign({goal});
  next_ = 0;
  goal_index_ = goal_index;
  plans_ = 0;
  ResetWatch();
}

void Guidance::ResetWatch() {
  ring_next_ = 0;
  ring_filled_ = 0;
  path_ = 0;
}

bool Guidance::Observe(const Eigen::Vector3d& p_WG) {
  if (!on_final_target() && (p_WG - target()).norm() < params_.via_tolerance) {
    ++next_;
    ResetWatch();
  }
  const double d = (p_WG - target()).norm();
  const std::size_t n = ring_.size();
  const Sample& newest = ring_[(ring_next_ + n - 1) % n];
  const double step = ring_filled_ > 0 ? (p_WG - newest.p_WG).norm() : 0.0;
  const bool full = ring_filled_ == n;
  // The oldest sample (one stall window ago) leaves the ring as this one enters.
  const Sample oldest = ring_[ring_next_];
  if (full) path_ -= oldest.step;
  ring_[ring_next_] = {p_WG, d, step};
  path_ += step;
  ring_next_ = (ring_next_ + 1) % n;
  ring_filled_ = std::min(ring_filled_ + 1, n);
  if (!params_.enabled || !full) return false;
  // The oldest sample still in the ring (a window ago) against this one.
  const Sample& then = ring_[ring_next_];
  const double path = std::max(0.0, path_ - then.step);
  const double progress = then.distance - d, displacement = (p_WG - then.p_WG).norm();
  const bool at_rest = path < 2.0 * params_.stall_progress;
  const bool oscillating = path > 3.0 * displacement;
  return progress < params_.stall_progress && (at_rest || oscillating);
}

double Guidance::OverHeight(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double* highest_point_z) const {
  // The strip: points whose horizontal distance to the segment from→to is within the corridor.
  const Eigen::Vector2d a = from.head<2>(), b = to.head<2>(), ab = b - a;
  const double len_sq = ab.squaredNorm();
  double highest = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < points_W_.cols(); ++i) {
    const Eigen::Vector2d p = points_W_.col(i).head<2>();
    const double s = len_sq > 0 ? std::clamp((p - a).dot(ab) / len_sq, 0.0, 1.0) : 0.0;
    if ((p - (a + s * ab)).norm() <= params_.corridor) highest = std::max(highest, points_W_(2, i));
  }
  if (highest_point_z) *highest_point_z = highest;
  if (!std::isfinite(highest)) return -std::numeric_limits<double>::infinity();
  return highest + params_.over_clearance + load_drop_;
}

}  // namespace craneguard
