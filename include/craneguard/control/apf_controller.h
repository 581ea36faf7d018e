#pragma once
/// @file
/// The paper's redundancy-resolution controller (section III, equations 3–11): a TCP
/// P-controller, artificial-potential-field repulsion at every avoidance point, end-effector
/// points added to the TCP velocity, body points resolved in the null space of the TCP task —
/// plus an optional safety layer (a velocity damper) that the paper does not have.

#include <string>

#include <Eigen/Core>

#include "craneguard/world/collision_world.h"

namespace craneguard {

inline constexpr int kMaxControlledJoints = 8;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxControlledJoints, 1>;
using PointJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxControlledJoints>;

struct ApfParams {
  double k_v = 0.8;           ///< 1/s, eq. (3) position gain
  double mu = 0.004;          ///< m³/s, eq. (4)–(5) repulsion coefficient
  double rho_o = 0.3;         ///< m, eq. (4) influence limit ρ_O (≤ the pairs' margins)
  double p_dot_max = 0.4;     ///< m/s, eq. (7) TCP speed bound
  double damping = 0.05;      ///< damped pseudo-inverse λ (m)
  double goal_tolerance = 0.05;  ///< m, a goal counts as reached within this
  /// Safety layer (not in the paper): limits each avoidance point's approach speed to
  /// (ρ − d_safe) / t_stop, so with the actuators' lag and the loop delay the point stops short
  /// of d_safe.
  bool safety_layer = true;
  double d_safe = 0.05;       ///< m
  double t_stop = 0.35;       ///< s: hydraulic lag + one period delay + reaction
  double control_period = 0.01;  ///< s, used by the joint-limit guard and the ramp
  /// TCP acceleration limit (not in the paper), m/s²: the commanded ṗ changes by at most this
  /// per second, so the hanging grabber is not set swinging. 0 disables it.
  double p_ddot_max = 0.5;
  /// The safety layer's swing allowance: the passive joints' deviation from plumb and its rate
  /// (against the pendulum frequency √(g/L)) give the swing amplitude A; an end-effector point
  /// at distance r from the hinge may swing A·r nearer. L in m; 0 disables the allowance.
  double swing_length = 0.6;
  double max_recovery_speed = 0.2;  ///< m/s the safety layer may push a point back out
  /// When the distance data cannot be trusted (stale, late, lost, disagreeing) the command ramps
  /// linearly from its last value to zero over this time rather than jumping, s.
  double stop_ramp_time = 0.3;

  /// @throws LoadError naming `where` and the key for non-positive or inconsistent values.
  void Validate(const std::string& where) const;
};

/// @throws LoadError naming file and key.
ApfParams LoadApfParams(const std::string& yaml_file, const std::string& section = "controller");

/// What one step decided, for logs and tests.
struct ApfStepInfo {
  Eigen::Vector3d p_dot_goal = Eigen::Vector3d::Zero();    ///< eq. (3)
  Eigen::Vector3d p_dot_repulse = Eigen::Vector3d::Zero(); ///< Σ eq. (5) over end-effector points
  Eigen::Vector3d p_dot = Eigen::Vector3d::Zero();         ///< eq. (6) after the bound (7)
  int end_effector_points = 0;
  int body_points = 0;
  int damped_points = 0;  ///< avoidance points whose approach the safety layer slowed
  double swing_amplitude = 0;  ///< rad, the grabber's estimated swing
  bool velocity_scaled = false;
  bool safety_stop = false;  ///< the constraints could not all be met: the task was dropped this cycle
};

/// Repulsive velocity of eq. (5): μ(1/ρ − 1/ρ_O)(1/ρ²)·n̂ for ρ ≤ ρ_O, else 0. n̂ points from
/// the obstacle to the avoidance point.
Eigen::Vector3d RepulsiveVelocity(double rho, const Eigen::Vector3d& nhat, double mu, double rho_o);

/// Eq. (7): scales ṗ so that its largest component is at most ṗ_max (the printed formula drops
/// the factor ṗ; this is its evident intent: keep the direction, bound the speed).
Eigen::Vector3d BoundVelocity(const Eigen::Vector3d& p_dot, double p_dot_max);

/// J† = Jᵀ(JJᵀ + λ²I)⁻¹, the damped right pseudo-inverse (3 × n → n × 3).
Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxControlledJoints, 3> DampedPseudoInverse(const PointJacobian& J, double lambda);

class ApfController {
 public:
  ApfController(const RobotModel& model, ApfParams params);

  /// One control step: the joint-velocity command (num_actuated) for the world's last update,
  /// the current q (all joints) and the goal p_WGd. RT-safe: no allocation, nothing thrown.
  /// With `avoidance` false only eq. (3), (7) and (8) act (the straight run).
  /// Forgets the ramp's state (call when the crane was stopped by other means).
  void Reset() {
    p_dot_last_.setZero();
    q_dot_last_.setZero();
    has_swing_ = false;
    stopping_ = false;
  }

  void Step(const CollisionWorld& world, const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& p_WGd,
            bool avoidance, Eigen::Ref<Eigen::VectorXd> q_dot_command, ApfStepInfo* info = nullptr) noexcept;

  /// The same step from distance results obtained elsewhere (a collision server): `kin` is the
  /// forward kinematics at q, `results[i]` answers `pairs[i]`.
  void Step(const KinematicsData& kin, const std::vector<WatchedPair>& pairs, const std::vector<PairResult>& results,
            const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& p_WGd, bool avoidance,
            Eigen::Ref<Eigen::VectorXd> q_dot_command, ApfStepInfo* info = nullptr) noexcept;

  /// A cycle without trustworthy distance data: the command ramps from where it was towards zero
  /// (reaching it after stop_ramp_time), so the hydraulics decelerate instead of jerking. Returns
  /// true once the command is zero. RT-safe.
  bool StopStep(Eigen::Ref<Eigen::VectorXd> q_dot_command) noexcept;

  const ApfParams& params() const { return params_; }
  /// True for links at or below the TCP (their avoidance points are end-effector points, eq. 6).
  bool is_end_effector_link(int link) const { return end_effector_[static_cast<std::size_t>(link)]; }

 private:
  const RobotModel* model_;
  ApfParams params_;
  std::vector<bool> end_effector_;
  JointVector q_dot_max_, q_lo_, q_hi_;
  Eigen::Vector3d p_dot_last_ = Eigen::Vector3d::Zero();  // the ramp's state (the last commanded ṗ)
  Eigen::Vector2d swing_last_ = Eigen::Vector2d::Zero();  // passive joints' deviation from plumb
  bool has_swing_ = false;
  JointVector q_dot_last_;               // the last command, where a stop ramp starts
  JointVector q_dot_stop_start_;
  Eigen::Vector3d p_dot_stop_start_ = Eigen::Vector3d::Zero();
  double stop_fraction_ = 1.0;  // of the command at the start of the stop still commanded
  int stop_cycles_ = 0;
  bool stopping_ = false;
};

}  // namespace craneguard
