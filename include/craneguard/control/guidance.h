#pragma once
// Guidance above the potential field. The APF with its safety filter is local: with the goal
// behind an obstacle it stalls against the obstacle (or against the filter's d_safe), or snakes
// along its face. A crane operator lifts the load over it, or swings around it. Guidance does
// the same: when the straight way to the goal does not keep its clearance, or when progress
// stalls, it searches a TCP path through what the crane knows (control/tcp_path_search.h: every
// link judged, the load hanging plumb) and steers the controller along it to a point `lookahead`
// ahead of the TCP. The APF and the safety filter stay the executors and keep everything clear;
// guidance only chooses the target. Every choice is deterministic (it depends on the map, the
// crane and the TCP only) and logged as an event. docs/guidance.md.

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "craneguard/control/tcp_path_search.h"
#include "craneguard/geometry/box.h"

namespace craneguard {

struct GuidanceParams {
  bool enabled = false;
  bool plan_at_start = true;    ///< search a path at a goal's start when the straight way does not keep `clearance`
  double stall_window = 4.0;    ///< s: less than stall_progress towards the goal in this time is a stall, [0.5, 60]
  double stall_progress = 0.05; ///< m, [0.001, 1]
  double cell = 0.3;            ///< m, the path search's grid, [0.1, 2]
  double clearance = 0.25;      ///< m every link keeps from what the crane knows along the path, [0, 2]
  double lookahead = 0.6;       ///< m along the path ahead of the TCP that the controller steers to, [0.05, 5]
  int max_evaluations = 6000;   ///< crane positions one search judges, [10, 1000000]
  int max_plans = 3;            ///< searches per goal, [0, 10]
  /// m the links keep from each other along the path, [0, 1]; 0 (the default) judges links
  /// against what the crane knows only. Near the path's ends it relaxes by clearance − d_safe,
  /// as the environment's clearance does. Why: an "around" path may pull the TCP in closer than
  /// the crane can fold without its own links meeting; the executor (the self pairs' repulsion
  /// and safety filter) then holds it short of the path.
  double self_clearance = 0;
  /// Looks before entering, per goal, [0, 50]: with lidars on the crane, when the way to a goal
  /// is blocked by space no scanner has observed and no path is found, guidance moves the crane
  /// (through what it knows) to where its lidars would see that space, waits there for the map,
  /// and plans again. 0: never (the goal is then tried as today and refused at its time limit).
  int max_looks = 6;

  /// @throws LoadError naming `where` and the key when a value is outside its range.
  void Validate(const std::string& where) const;
};

/// The optional `guidance:` section of a scenario file (defaults when absent). @throws LoadError.
GuidanceParams LoadGuidanceParams(const std::string& yaml_file);

struct GuidanceEvent {
  double t = 0;         ///< s, simulation (or controller) time
  int goal = -1;        ///< the goal's index
  std::string what;     ///< one line: what was seen and what was chosen
  std::vector<Eigen::Vector3d> via;  ///< the path's corners between the TCP and the goal (W, m); empty: none
};

class Guidance {
 public:
  /// `bounds`: the volume the TCP path stays in (the mapped volume; empty: unbounded).
  /// `end_clearance`: what a path keeps near its ends, which may lie near things (the safety
  /// filter's d_safe). `clearance_at`: the crane's clearance with the TCP at a point (see
  /// ClearanceAt); it is called only from Start and Plan.
  Guidance(const GuidanceParams& params, double control_period, Aabb bounds, double end_clearance, ClearanceAt clearance_at);

  /// A new goal from the TCP at p_WG in configuration q: the goal itself is the target, unless
  /// plan_at_start and the straight way does not keep the clearance; then a path is searched.
  void Start(const Eigen::Vector3d& goal, int goal_index, const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, double t);

  /// The target this cycle's controller steers to.
  const Eigen::Vector3d& target() const { return target_; }
  bool on_final_target() const { return on_final_; }
  /// The path being followed, from where it was planned to the goal (just the goal: none).
  const std::vector<Eigen::Vector3d>& path() const { return path_; }

  /// One cycle's TCP position: moves the target along the path, and returns true when the crane
  /// has stalled: less than stall_progress nearer to the goal (along the path) over the stall
  /// window, while at rest (under 2·stall_progress of travel) or oscillating (travel more than
  /// three times the displacement). A steady creep is neither, and is left to the APF.
  /// Allocation-free.
  bool Observe(const Eigen::Vector3d& p_WG);

  /// Searches a path from the TCP at p_WG (configuration q) to the goal and follows it when one is
  /// found. Returns whether a path was set; either way the decision is logged in events().
  bool Plan(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, double t, const char* because);

  /// Looking before entering: from the TCP at p_WG (configuration q), the nearest position
  /// reachable through what the crane knows, every position on the way keeping end_clearance
  /// (d_safe: the executor's own margin), where `score` counts the most of what is to be seen
  /// (SearchTcpViewpoint), followed when one is found; logged either way with `what`. The caller
  /// ends the look with Start (the goal again, planned on the map the look filled).
  TcpViewpointResult Look(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, double t, const ViewScore& score, int enough,
                          const std::string& what);

  /// Whether the straight segment from p_WG to the goal keeps the clearance (samples every cell/2).
  bool StraightWayClear(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q, Eigen::Vector3d* blocked_at) const;

  const std::vector<GuidanceEvent>& events() const { return events_; }
  const GuidanceParams& params() const { return params_; }

 private:
  void ResetWatch();
  void Follow(std::vector<Eigen::Vector3d> path);
  double Remaining(const Eigen::Vector3d& p_WG) const;  // to the goal, along the path
  void Log(double t, std::string what, std::vector<Eigen::Vector3d> via = {});

  GuidanceParams params_;
  Aabb bounds_;
  double end_clearance_;
  ClearanceAt clearance_at_;
  struct Sample {
    Eigen::Vector3d p_WG;
    double remaining;  // to the goal, along the path
    double step;       // travel since the sample before
  };
  std::vector<Sample> ring_;  // the stall window, one sample a cycle
  std::size_t ring_next_ = 0, ring_filled_ = 0;
  double travel_ = 0;  // over the samples in the ring
  std::vector<Eigen::Vector3d> path_;    // planned from, corners, goal (or just the goal)
  std::vector<double> arc_;              // arc length at each path point
  std::size_t segment_ = 0;              // the segment the TCP was last projected on
  double s_ = 0;                         // the TCP's projection, arc length
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  bool on_final_ = true;
  int goal_index_ = -1;
  int plans_ = 0;
  std::vector<GuidanceEvent> events_;
};

}  // namespace craneguard
