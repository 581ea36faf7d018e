#pragma once
// Guidance above the potential field. The APF with its safety filter is local: with the goal
// behind an obstacle it stalls against the obstacle (or against the filter's d_safe). A crane
// operator then lifts the load over it. Guidance watches the progress towards the target; when
// it stalls it plans intermediate targets over the obstacles between the TCP and the goal, from
// what the crane knows of its surroundings (the environment cloud, in W): straight up until the
// hanging load clears the highest known point in a strip along the path, across at that height,
// then down to the goal. The APF and the safety filter stay the executors, and they keep
// everything clear on the way; guidance only chooses targets. Every choice is deterministic (it
// depends on the cloud and the TCP only) and logged as an event.

#include <algorithm>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace craneguard {

struct GuidanceParams {
  /// Off by default: on the pole scene, the configuration the crane ends in after going over
  /// the box brought the extension within 2 mm of the pole's top, which lies above the mapped
  /// volume (the working area ends at 2.2 m) and which the crane therefore cannot see. Until the
  /// space above the map is handled, guidance is a scenario's explicit choice.
  bool enabled = false;
  double stall_window = 4.0;    ///< s: less than stall_progress towards the target in this time is a stall, [0.5, 60]
  double stall_progress = 0.05; ///< m, [0.001, 1]
  double corridor = 0.6;        ///< m: half-width of the strip along the path whose points the load must clear, [0, 5]
  double over_clearance = 0.35; ///< m between the highest point in the strip and the load's lowest point, [0, 5]
  double via_tolerance = 0.15;  ///< m: an intermediate target counts as reached within this, [0.01, 1]
  int max_plans = 2;            ///< plans per goal, [0, 10]

  /// @throws LoadError naming `where` and the key when a value is outside its range.
  void Validate(const std::string& where) const;
};

/// The optional `guidance:` section of a scenario file (defaults when absent). @throws LoadError.
GuidanceParams LoadGuidanceParams(const std::string& yaml_file);

struct GuidanceEvent {
  double t = 0;         ///< s, simulation (or controller) time
  int goal = -1;        ///< the goal's index
  std::string what;     ///< one line: what was seen and what was chosen
  std::vector<Eigen::Vector3d> via;  ///< the intermediate targets chosen (W, m); empty: none
};

class Guidance {
 public:
  /// `points_W`: what the crane knows of its surroundings (W, m). `load_drop`: how far the lowest
  /// point of the hanging load is below the TCP, m. `mapped_top_z`: the top of the volume the
  /// map covers (the working area's), m: an obstacle that reaches it may go on above it, so
  /// the load is never planned over it (+inf: no ceiling).
  Guidance(const GuidanceParams& params, Eigen::Matrix3Xd points_W, double load_drop, double control_period,
           double mapped_top_z = std::numeric_limits<double>::infinity());

  /// A new goal: the target is the goal itself until a stall.
  void Start(const Eigen::Vector3d& goal, int goal_index);

  /// The target this cycle's controller steers to.
  const Eigen::Vector3d& target() const { return targets_[static_cast<std::size_t>(next_)]; }
  bool on_final_target() const { return next_ + 1 == static_cast<int>(targets_.size()); }

  /// One cycle's TCP position: moves on when an intermediate target is reached, and returns true
  /// when the crane has stalled on the way to the current target and a plan may help: less than
  /// stall_progress nearer to it over the stall window, while at rest (under 2·stall_progress of
  /// travel) or oscillating (travel more than three times the displacement). Creeping along a
  /// face towards a corner is neither, and is left to the APF.
  bool Observe(const Eigen::Vector3d& p_WG);

  /// Plans over the obstacles between p_WG and the goal. `reachable(p)` says whether the crane can
  /// hold its TCP at p clear of everything it knows. Returns whether intermediate targets were
  /// set; either way the decision is logged in events().
  template <typename Reachable>
  bool PlanOver(const Eigen::Vector3d& p_WG, double t, Reachable&& reachable);

  /// The height the TCP must reach to carry the load over the strip from `from` to `to`, m.
  double OverHeight(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double* highest_point_z) const;

  const std::vector<GuidanceEvent>& events() const { return events_; }
  const GuidanceParams& params() const { return params_; }

 private:
  void ResetWatch();

  GuidanceParams params_;
  Eigen::Matrix3Xd points_W_;
  double load_drop_;
  double mapped_top_z_;
  struct Sample {
    Eigen::Vector3d p_WG;
    double distance;  // to the target
    double step;      // travel since the sample before
  };
  std::vector<Sample> ring_;  // the stall window, one sample a cycle
  std::size_t ring_next_ = 0, ring_filled_ = 0;
  double path_ = 0;  // travel over the samples in the ring
  std::vector<Eigen::Vector3d> targets_;  // intermediate targets, then the goal
  int next_ = 0;
  int goal_index_ = -1;
  int plans_ = 0;
  std::vector<GuidanceEvent> events_;
};

template <typename Reachable>
bool Guidance::PlanOver(const Eigen::Vector3d& p_WG, double t, Reachable&& reachable) {
  GuidanceEvent e;
  e.t = t;
  e.goal = goal_index_;
  const Eigen::Vector3d goal = targets_.back();
  if (plans_ >= params_.max_plans) {
    e.what = "stalled again; no plan left for this goal (max_plans " + std::to_string(params_.max_plans) + ")";
    events_.push_back(e);
    ResetWatch();
    return false;
  }
  ++plans_;
  double highest = 0;
  const double z = std::max({OverHeight(p_WG, goal, &highest), p_WG.z(), goal.z()});
  const Eigen::Vector3d up(p_WG.x(), p_WG.y(), z), across(goal.x(), goal.y(), z);
  auto fmt = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2f", v);
    return std::string(b);
  };
  if (highest + params_.over_clearance > mapped_top_z_) {
    e.what = "stalled; the obstacle in the strip reaches " + fmt(highest) + " m, within " + fmt(params_.over_clearance) +
             " m of the mapped volume's top (" + fmt(mapped_top_z_) + " m): its height is unknown, so not over it";
    events_.push_back(e);
    ResetWatch();
    return false;
  }
  if (z <= p_WG.z() + params_.via_tolerance) {
    e.what = "stalled at height " + fmt(p_WG.z()) + " m, already above the strip's highest point (" + fmt(highest) +
             " m): going over does not help";
    events_.push_back(e);
    ResetWatch();
    return false;
  }
  if (!reachable(up) || !reachable(across)) {
    e.what = "stalled; over the obstacle needs the TCP at " + fmt(z) + " m (highest point " + fmt(highest) +
             " m), which the crane cannot reach clear of what it knows";
    events_.push_back(e);
    ResetWatch();
    return false;
  }
  targets_.assign({up, across, goal});
  next_ = 0;
  e.what = "stalled; over the obstacle: up to " + fmt(z) + " m (highest point in the strip " + fmt(highest) +
           " m, load " + fmt(load_drop_) + " m below the TCP), across, down to the goal";
  e.via = {up, across};
  events_.push_back(e);
  ResetWatch();
  return true;
}

}  // namespace craneguard
