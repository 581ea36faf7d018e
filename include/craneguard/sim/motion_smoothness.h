#pragma once

#include <vector>

#include <Eigen/Core>

namespace craneguard {

/// How smoothly one goal was approached, from the cycles the controller saw. Peak TCP
/// acceleration and swing are the judge's (JudgeStats), measured at every simulation step.
struct GoalSmoothness {
  /// Per actuated joint: sign changes of its speed, each side counted only beyond
  /// ±kReversalSpeedFraction of the joint's maximum speed (so standing still is not a reversal).
  std::vector<int> joint_speed_reversals;
  /// Per actuated joint: the largest |Δq̇| / Δt between consecutive cycles, rad/s² or m/s².
  std::vector<double> peak_joint_acceleration;
  double path_length = 0;          ///< m of TCP travel during the goal
  double straight_line = 0;        ///< m from the TCP at the goal's start to the goal
  double path_ratio = 1;           ///< path_length / straight_line (1 when the line is < 1 mm)
  double height_overshoot = 0;     ///< m the TCP rose above both its start height and the goal's
  /// Approach–retreat cycles: the smallest true clearance fell within the margin, rose by at
  /// least kApproachRetreatHysteresis, then fell by as much again (snaking along a face).
  int approach_retreat_cycles = 0;

  int total_joint_speed_reversals() const;
};

/// Speed reversals count beyond ±5 % of a joint's maximum speed.
inline constexpr double kReversalSpeedFraction = 0.05;
/// m: a clearance swing smaller than this is not an approach–retreat cycle. 3 cm: above the
/// clouds' sampling ripple as a link slides along a flat face (~1 cm), far below a retreat.
inline constexpr double kApproachRetreatHysteresis = 0.03;

/// Accumulates GoalSmoothness cycle by cycle (no per-cycle allocation after Start).
class SmoothnessMeter {
 public:
  /// max_speed: per actuated joint (> 0); margin: m, the clearance below which a dip counts.
  SmoothnessMeter(std::vector<double> max_speed, double margin);

  void Start(const Eigen::Vector3d& p_WG_start, const Eigen::Vector3d& p_WG_goal);
  /// One control cycle: time s, actuated joint speeds, the TCP, and the judge's true clearance
  /// since the last cycle (m, signed).
  void Observe(double t, const Eigen::Ref<const Eigen::VectorXd>& q_dot_actuated, const Eigen::Vector3d& p_WG,
               double clearance);
  const GoalSmoothness& goal() const { return goal_; }

 private:
  std::vector<double> max_speed_;
  double margin_;
  GoalSmoothness goal_;
  Eigen::Vector3d goal_WG_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_WG_ = Eigen::Vector3d::Zero();
  double top_z_ = 0;
  std::vector<int> sign_;  // per joint: the last speed sign beyond the threshold (0: none yet)
  Eigen::VectorXd last_q_dot_;
  double last_t_ = 0;
  bool has_last_ = false;
  bool retreating_ = false;  // clearance: rising after a dip (true) or falling towards one (false)
  double extreme_ = 0;       // the lowest clearance while falling, the highest while rising
};

/// The goals' smoothness combined for a run: reversals summed, peaks and ratios the largest.
GoalSmoothness CombineSmoothness(const std::vector<GoalSmoothness>& goals);

}  // namespace craneguard
