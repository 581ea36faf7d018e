#include "craneguard/control/guidance.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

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
  check("cell", cell, 0.1, 2);
  check("clearance", clearance, 0, 2);
  check("lookahead", lookahead, 0.05, 5);
  check("max_evaluations", max_evaluations, 10, 1000000);
  check("max_plans", max_plans, 0, 10);
  check("self_clearance", self_clearance, 0, 1);
  check("max_looks", max_looks, 0, 50);
}

GuidanceParams LoadGuidanceParams(const std::string& yaml_file) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  GuidanceParams p;
  if (!root.Has("guidance")) return p;
  const auto r = root.Child("guidance");
  r.CheckKeys({"enabled", "plan_at_start", "stall_window", "stall_progress", "cell", "clearance", "lookahead", "max_evaluations",
               "max_plans", "self_clearance", "max_looks"});
  p.enabled = r.Bool("enabled", p.enabled);
  p.plan_at_start = r.Bool("plan_at_start", p.plan_at_start);
  p.stall_window = r.Double("stall_window", p.stall_window, 0.5, 60, "s");
  p.stall_progress = r.Double("stall_progress", p.stall_progress, 0.001, 1, "m");
  p.cell = r.Double("cell", p.cell, 0.1, 2, "m");
  p.clearance = r.Double("clearance", p.clearance, 0, 2, "m");
  p.lookahead = r.Double("lookahead", p.lookahead, 0.05, 5, "m");
  p.max_evaluations = r.Int("max_evaluations", p.max_evaluations, 10, 1000000);
  p.max_plans = r.Int("max_plans", p.max_plans, 0, 10);
  p.self_clearance = r.Double("self_clearance", p.self_clearance, 0, 1, "m");
  p.max_looks = r.Int("max_looks", p.max_looks, 0, 50);
  return p;
}

namespace {

std::string Fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

// Near its ends a path keeps only end_clearance, over the larger of two cells and 0.6 m: a goal
// may lie near things, and the TCP that starts it may too.
TcpPathSearchParams SearchParams(const GuidanceParams& p, double end_clearance) {
  TcpPathSearchParams s;
  s.cell = p.cell;
  s.clearance = std::max(p.clearance, end_clearance);
  s.end_clearance = end_clearance;
  s.end_radius = std::max(2.0 * p.cell, 0.6);
  s.max_evaluations = p.max_evaluations;
  return s;
}

}  // namespace

Guidance::Guidance(const GuidanceParams& params, double control_period, Aabb bounds, double end_clearance, ClearanceAt clearance_at)
    : params_(params), bounds_(bounds), end_clearance_(end_clearance), clearance_at_(std::move(clearance_at)) {
  params_.Validate("guidance");
  CG_THROW_UNLESS(control_period > 0, "guidance: control period must be > 0");
  CG_THROW_UNLESS(std::isfinite(end_clearance) && end_clearance >= 0, "guidance: end clearance must be finite and ≥ 0, got ", end_clearance);
  CG_THROW_UNLESS(static_cast<bool>(clearance_at_), "guidance: no clearance function");
  const auto cycles = static_cast<std::size_t>(std::ceil(params_.stall_window / control_period));
  ring_.assign(std::max<std::size_t>(cycles, 2), Sample{Eigen::Vector3d::Zero(), 0.0, 0.0});
  path_.reserve(64);
  arc_.reserve(64);
}

void Guidance::Log(double t, std::string what, std::vector<Eigen::Vector3d> via) {
  GuidanceEvent e;
  e.t = t;
  e.goal = goal_index_;
  e.what = std::move(what);
  e.via = std::move(via);
  events_.push_back(std::move(e));
}

void Guidance::Start(const Eigen::Vector3d& goal, int goal_index, const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, double t) {
  goal_index_ = goal_index;
  plans_ = 0;
  Follow({goal});
  ResetWatch();
  if (!params_.enabled || !params_.plan_at_start) return;
  Eigen::Vector3d blocked = goal;
  if (StraightWayClear(p_WG, q, &blocked)) return;
  Plan(p_WG, q, t, ("the straight way does not keep " + Fmt(params_.clearance) + " m at (" + Fmt(blocked.x()) + ", " +
                    Fmt(blocked.y()) + ", " + Fmt(blocked.z()) + ")").c_str());
}

bool Guidance::StraightWayClear(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, Eigen::Vector3d* blocked_at) const {
  return StraightTcpPathClear(p_WG, q, path_.back(), SearchParams(params_, end_clearance_), clearance_at_, blocked_at);
}

bool Guidance::Plan(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, double t, const char* because) {
  const std::string why = because;
  if (plans_ >= params_.max_plans) {
    Log(t, why + "; no search left for this goal (max_plans " + std::to_string(params_.max_plans) + ")");
    ResetWatch();
    return false;
  }
  ++plans_;
  const Eigen::Vector3d goal = path_.back();
  const TcpPathSearchResult r = SearchTcpPath(p_WG, q, goal, bounds_, SearchParams(params_, end_clearance_), clearance_at_);
  if (!r.found) {
    Log(t, why + "; " + r.why + ": the APF goes on alone");
    ResetWatch();
    return false;
  }
  // What the path does, for the log: how high it lifts and how far aside it swings.
  const Eigen::Vector2d a = p_WG.head<2>(), ab = goal.head<2>() - a;
  double top = std::max(p_WG.z(), goal.z()), aside = 0, length = 0;
  for (std::size_t i = 1; i + 1 < r.path_W.size(); ++i) {
    const Eigen::Vector3d& v = r.path_W[i];
    top = std::max(top, v.z());
    const double s = ab.squaredNorm() > 0 ? std::clamp((v.head<2>() - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    aside = std::max(aside, (v.head<2>() - (a + s * ab)).norm());
  }
  for (std::size_t i = 1; i < r.path_W.size(); ++i) length += (r.path_W[i] - r.path_W[i - 1]).norm();
  const double lift = top - std::max(p_WG.z(), goal.z());
  const std::string kind = lift > 0.3 && aside > 0.3 ? "over and around" : lift > 0.3 ? "over" : aside > 0.3 ? "around" : "beside";
  std::vector<Eigen::Vector3d> corners(r.path_W.begin() + 1, r.path_W.end() - 1);
  Log(t,
      why + "; a path " + kind + " what the crane knows: " + std::to_string(corners.size()) + " corners, " + Fmt(length) + " m (straight " +
          Fmt((goal - p_WG).norm()) + " m), up to " + Fmt(top) + " m, " + Fmt(aside) + " m aside; " + std::to_string(r.evaluations) +
          " positions judged",
      corners);
  Follow(r.path_W);
  ResetWatch();
  return true;
}

TcpViewpointResult Guidance::Look(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, double t, const ViewScore& score, int enough,
                                  const std::string& what) {
  // A look is a short move the executor makes keeping d_safe: positions keeping end_clearance are
  // reachable for it, where a path's `clearance` would leave a crane near unobserved space none.
  TcpPathSearchParams look = SearchParams(params_, end_clearance_);
  look.clearance = end_clearance_;
  const TcpViewpointResult r = SearchTcpViewpoint(p_WG, q, bounds_, look, clearance_at_, score, enough);
  if (!r.found) {
    Log(t, what + "; " + r.why);
    ResetWatch();
    return r;
  }
  double length = 0;
  for (std::size_t i = 1; i < r.path_W.size(); ++i) length += (r.path_W[i] - r.path_W[i - 1]).norm();
  const Eigen::Vector3d& v = r.path_W.back();
  Log(t,
      what + "; looking from (" + Fmt(v.x()) + ", " + Fmt(v.y()) + ", " + Fmt(v.z()) + "), " + Fmt(length) + " m away: it would see " +
          std::to_string(r.score) + " of " + std::to_string(enough) + "; " + std::to_string(r.evaluations) + " positions judged",
      std::vector<Eigen::Vector3d>(r.path_W.begin() + 1, r.path_W.end()));
  Follow(r.path_W);
  ResetWatch();
  return r;
}

void Guidance::Follow(std::vector<Eigen::Vector3d> path) {
  path_ = std::move(path);
  arc_.assign(path_.size(), 0.0);
  for (std::size_t i = 1; i < path_.size(); ++i) arc_[i] = arc_[i - 1] + (path_[i] - path_[i - 1]).norm();
  segment_ = 0;
  s_ = 0;
  on_final_ = path_.size() < 2 || params_.lookahead >= arc_.back();
  target_ = on_final_ ? path_.back() : path_.front();
  if (!on_final_) {
    // The first target: lookahead along the path from where it starts.
    std::size_t i = 0;
    while (i + 2 < path_.size() && arc_[i + 1] < params_.lookahead) ++i;
    const double len = arc_[i + 1] - arc_[i];
    target_ = path_[i] + (path_[i + 1] - path_[i]) * (len > 0 ? (params_.lookahead - arc_[i]) / len : 1.0);
  }
}

void Guidance::ResetWatch() {
  ring_next_ = 0;
  ring_filled_ = 0;
  travel_ = 0;
}

double Guidance::Remaining(const Eigen::Vector3d& p_WG) const {
  if (path_.size() < 2) return (p_WG - path_.back()).norm();
  const std::size_t i = segment_;
  const double len = arc_[i + 1] - arc_[i];
  const Eigen::Vector3d on = path_[i] + (path_[i + 1] - path_[i]) * (len > 0 ? (s_ - arc_[i]) / len : 0.0);
  return (arc_.back() - s_) + (p_WG - on).norm();
}

bool Guidance::Observe(const Eigen::Vector3d& p_WG) {
  if (path_.size() >= 2) {
    // The TCP's projection on the path: on this segment or the next two, never going back.
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_segment = segment_;
    double best_s = s_;
    for (std::size_t i = segment_; i + 1 < path_.size() && i <= segment_ + 2; ++i) {
      const Eigen::Vector3d d = path_[i + 1] - path_[i];
      const double len_sq = d.squaredNorm();
      const double u = len_sq > 0 ? std::clamp((p_WG - path_[i]).dot(d) / len_sq, 0.0, 1.0) : 0.0;
      const double dist = (p_WG - (path_[i] + u * d)).norm();
      if (dist < best) {
        best = dist;
        best_segment = i;
        best_s = arc_[i] + u * std::sqrt(len_sq);
      }
    }
    if (best_s >= s_) {
      segment_ = best_segment;
      s_ = best_s;
    }
    const double s_target = s_ + params_.lookahead;
    if (s_target >= arc_.back()) {
      on_final_ = true;
      target_ = path_.back();
    } else {
      std::size_t i = segment_;
      while (i + 2 < path_.size() && arc_[i + 1] < s_target) ++i;
      const double len = arc_[i + 1] - arc_[i];
      target_ = path_[i] + (path_[i + 1] - path_[i]) * (len > 0 ? (s_target - arc_[i]) / len : 1.0);
    }
  }
  const double remaining = Remaining(p_WG);
  const std::size_t n = ring_.size();
  const Sample& newest = ring_[(ring_next_ + n - 1) % n];
  const double step = ring_filled_ > 0 ? (p_WG - newest.p_WG).norm() : 0.0;
  const bool full = ring_filled_ == n;
  // The oldest sample (one stall window ago) leaves the ring as this one enters.
  const Sample oldest = ring_[ring_next_];
  if (full) travel_ -= oldest.step;
  ring_[ring_next_] = {p_WG, remaining, step};
  travel_ += step;
  ring_next_ = (ring_next_ + 1) % n;
  ring_filled_ = std::min(ring_filled_ + 1, n);
  if (!params_.enabled || !full) return false;
  // The oldest sample still in the ring (a window ago) against this one.
  const Sample& then = ring_[ring_next_];
  const double travel = std::max(0.0, travel_ - then.step);
  const double progress = then.remaining - remaining, displacement = (p_WG - then.p_WG).norm();
  const bool at_rest = travel < 2.0 * params_.stall_progress;
  const bool oscillating = travel > 3.0 * displacement;
  return progress < params_.stall_progress && (at_rest || oscillating);
}

}  // namespace craneguard
