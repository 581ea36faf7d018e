#pragma once
/// @file
/// The paper's redundancy-resolution controller (section III, equations 3–11): a TCP
/// P-controller, artificial-potential-field repulsion at every avoidance point, end-effector
/// points added to the TCP velocity, body points resolved in the null space of the TCP task —
/// plus the safety filter (control/safety_filter.h) that the paper does not have.

#include <string>

#include <Eigen/Core>

#include "craneguard/control/actuator_model.h"
#include "craneguard/control/safety_filter.h"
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
  /// Safety filter (not in the paper, control/safety_filter.h): every avoidance point must be
  /// able to stop, braking as the configured actuators allow, before its clearance reaches d_safe.
  bool safety_layer = true;
  double d_safe = 0.05;       ///< m
  double control_period = 0.01;  ///< s, used by the joint-limit guard and the ramp
  /// TCP acceleration limit (not in the paper), m/s²: the commanded ṗ changes by at most this
  /// per second, so the hanging grabber is not set swinging; the filter's backup brakes at it.
  /// 0 disables the ramp (the filter then brakes at 0.5 m/s²).
  double p_ddot_max = 0.5;
  double max_recovery_speed = 0.2;  ///< m/s the safety layer may push a point back out
  /// When the distance data cannot be trusted (stale, late, lost, disagreeing) the command ramps
  /// linearly from its last value to zero over this time rather than jumping, s.
  double stop_ramp_time = 0.3;
  /// Within this distance of the target the end-effector points' repulsion fades with the square
  /// of the distance (not in the paper), m; 0 keeps the paper's full repulsion. Without it a goal
  /// within ρ_O of an obstacle or the floor is not where the field has its minimum: the TCP comes
  /// to rest where attraction and repulsion balance, up to ~0.1 m short. Faded, attraction
  /// (linear in the error) always wins near the goal; the safety filter still keeps d_safe.
  double goal_fade = 0.3;
  /// Joint-limit avoidance in the null space of the TCP task (not in the paper), 1/s; 0 (the
  /// default) leaves it out. A joint within `joint_limit_band` of a position limit is driven back
  /// towards the band's edge at this rate (m/s or rad/s per m or rad inside the band), projected
  /// into the null space, so the TCP's motion is unchanged. Why: the damped pseudo-inverse of
  /// eq. (8) lets a joint run into its limit (the telescope retracts to 0 m while the TCP is pulled
  /// in); at the limit the crane has lost its one redundant degree of freedom, and neither the
  /// body points' null-space term (eq. 11) nor the safety filter can use it any more.
  double joint_limit_gain = 0;
  /// The band, as a fraction of each joint's range (lower to upper), in (0, 0.5).
  double joint_limit_band = 0.1;
  /// The safety filter's margin brake (SafetyFilterParams::margin_brake), off by default.
  bool margin_brake = false;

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
  int damped_points = 0;  ///< avoidance points whose approach the safety filter slowed
  double swing_amplitude = 0;  ///< rad, the grabber's swing bound from its energy
  SafetyFilterInfo filter;    ///< what the safety filter did
  double commanded_tcp_acceleration = 0;  ///< m/s², |J_G(q̇ − q̇_last)|/T of the command
  /// The filtered command changed the TCP velocity faster than p_ddot_max; a blend towards the
  /// last command's own backup step, checked by the filter, brought it back within the limit.
  bool acceleration_governed = false;
  /// The filtered command breaks p_ddot_max and no smoother command keeps the constraints: the
  /// limit is broken to stay safe (counted by the simulator as an acceleration-limit break).
  bool acceleration_needed_for_safety = false;
  bool velocity_scaled = false;
  bool safety_stop = false;  ///< the constraints could not all be met: the task was dropped this cycle
  int joints_near_limit = 0;  ///< joints the joint-limit term pushed back this cycle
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
  /// `actuators` is the hydraulics the safety filter predicts stops with (the scenario's
  /// `actuators:` section), `uncertainty` how far the real crane's may differ from it (the
  /// scenario's `actuator_uncertainty:`; nothing stated: the crane is taken to be the model).
  ApfController(const RobotModel& model, ApfParams params, const ActuatorParams& actuators = {},
                const ActuatorUncertainty& uncertainty = {});

  /// One control step: the joint-velocity command (num_actuated) for the world's last update,
  /// the current q (all joints) and the goal p_WGd. RT-safe: no allocation, nothing thrown.
  /// With `avoidance` false only eq. (3), (7) and (8) act (the straight run).
  /// Forgets the ramp's state (call when the crane was stopped by other means).
  void Reset() {
    p_dot_last_.setZero();
    q_dot_last_.setZero();
    stopping_ = false;
    filter_.Reset();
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

  const SafetyFilter& filter() const { return filter_; }
  /// True for links at or below the TCP (their avoidance points are end-effector points, eq. 6).
  bool is_end_effector_link(int link) const { return end_effector_[static_cast<std::size_t>(link)]; }

 private:
  /// Brings the filtered command's TCP acceleration within p_ddot_max when a command that the
  /// filter admits exists (docs/safety_filter.md, "Staying inside the acceleration limit").
  template <typename Limit>
  void GovernAcceleration(const PointJacobian& J_G, Limit&& limit, JointVector* q_dot, ApfStepInfo* out) noexcept;

  const RobotModel* model_;
  ApfParams params_;
  std::vector<bool> end_effector_;
  JointVector q_dot_max_, q_lo_, q_hi_;
  Eigen::Vector3d p_dot_last_ = Eigen::Vector3d::Zero();  // the ramp's state (the last commanded ṗ)
  SafetyFilter filter_;
  JointVector q_dot_last_;               // the last command, where a stop ramp starts
  JointVector q_dot_stop_start_;
  Eigen::Vector3d p_dot_stop_start_ = Eigen::Vector3d::Zero();
  double stop_fraction_ = 1.0;  // of the command at the start of the stop still commanded
  int stop_cycles_ = 0;
  bool stopping_ = false;
};

}  // namespace craneguard
