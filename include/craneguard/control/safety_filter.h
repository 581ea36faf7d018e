#pragma once
/// @file
/// The safety filter (not in the paper): bends the APF's joint-speed command so that every
/// avoidance point can still stop before its clearance reaches d_safe, braking as the hydraulics
/// allow after the command delay and the lag. Derivation in docs/safety_filter.md.
///
/// Each cycle it predicts, with the same actuator equations the simulator integrates
/// (control/actuator_model.h: delay line, deadband, lag, acceleration and speed limits), the
/// joint displacement Δq(t) from now to standstill if the candidate command is sent now and the
/// command then ramps to zero with the TCP decelerating at p_ddot_max (the backup). An avoidance
/// point with clearance d, direction n̂ and separation gradient g = J_Oᵀn̂ approaches by
/// max_t(−g·Δq(t)); that plus the hanging grabber's possible swing must stay ≤ d − d_safe.
/// Points beyond the margin are bounded by the margin itself: no corner of a link may move
/// farther than margin − (the pair's bound terms) − d_safe before it stops. Corrections go first through the null space
/// of the TCP task; only what the null space cannot do changes the TCP velocity. When the gentle
/// backup cannot be kept it falls back to braking as hard as the hydraulics allow (the TCP
/// acceleration limit is then broken: counted), and when even that fails it drops the task and
/// only backs away (a safety stop). Each actuated joint's end stops are constraints of the same
/// form: the joint's predicted travel to standstill must end within its range, so it brakes to its
/// limit within the hydraulics' deceleration instead of hitting it.

#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "craneguard/control/actuator_model.h"
#include "craneguard/control/actuator_uncertainty.h"
#include "craneguard/control/swing_allowance.h"
#include "craneguard/world/collision_world.h"

namespace craneguard {

inline constexpr int kMaxFilterJoints = 8;
using FilterVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxFilterJoints, 1>;
using FilterMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxFilterJoints, kMaxFilterJoints>;
using FilterJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxFilterJoints>;

/// The clearance the filter uses for a pair: the certified lower bound on the true clearance
/// (PairResult::clearance_lower_bound_m: the point distance minus the links' covering radii and
/// the environment's spacing, voxel and noise terms), so that d_safe is kept by the steel, not by
/// the sample points. A result without a bound (NaN: a bare backend's, never the world's) falls
/// back to its distance. Beyond the margin the bound is margin − terms (what may lie just beyond).
inline double FilterClearance(const PairResult& r) noexcept {
  return std::isnan(r.clearance_lower_bound_m) ? r.distance : r.clearance_lower_bound_m;
}

struct SafetyFilterParams {
  double d_safe = 0.08;              ///< m: clearance a stop must keep
  double max_recovery_speed = 0.2;   ///< m/s a point may be pushed back out when inside d_safe
  double p_ddot_max = 0.5;           ///< m/s², TCP deceleration of the backup ramp (> 0)
  double control_period = 0.01;      ///< s
  /// Brake a link that leaves its margin one step down the last command's ramp when that keeps
  /// every point within a margin (SafetyFilterInfo::margin_brake). Off by default: it keeps the
  /// paper run's commanded TCP acceleration within its limit, and it also leaves the faster
  /// paper run (paper_fast.yaml) held short of its second goal.
  bool margin_brake = false;
};

struct SafetyFilterInfo {
  int constraints = 0;      ///< avoidance points watched (joint end stops among them)
  int joint_limits = 0;     ///< of them, joint end stops near enough for the stop to reach
  int active = 0;           ///< of them, points whose approach the filter had to slow
  bool changed = false;     ///< the command was changed
  bool task_altered = false;   ///< the correction changed the TCP velocity (the null space did not suffice)
  bool hard_brake = false;     ///< the gentle backup could not be kept: relies on braking at the hydraulic limit
  bool safety_stop = false;    ///< even that failed: the task was dropped, the crane only backs away
  /// Only the margin's speed bound (links beyond their margin) could not be kept, every point
  /// within a margin could: the last command brakes one step down its own backup ramp (the TCP
  /// slowing at p_ddot_max) instead of a hard brake or a safety stop. A link leaving its margin
  /// at the speed the closest point allowed meets the all-directions bound beyond it at once.
  bool margin_brake = false;
  bool speed_limited = false;  ///< the margin's speed bound (points beyond the margin) scaled the command
  bool slowed_for_bound = false;  ///< a pair reported only a lower bound (budget exhausted): slowed down
  double swing_amplitude = 0;  ///< rad, the grabber's swing bound from its energy (any damping)
  double worst_slack = 0;      ///< m, smallest (d − d_safe − swing − stop approach) over the points
};

class SafetyFilter {
 public:
  static constexpr int kMaxConstraints = 64;
  static constexpr int kMaxCheckpoints = 200;

  /// `actuators` is the model the filter predicts with; `uncertainty`, when stated, the box the
  /// real plant's parameters lie in: every stop is then also predicted with the box's two extreme
  /// plants (ActuatorUncertainty::Extremes, each with its own state driven by the commands sent)
  /// and each constraint takes the worst of the three, the swing the largest amplitude over the
  /// pendulum lengths (docs/safety_filter.md, "A plant that differs from the model").
  SafetyFilter(const RobotModel& model, const ActuatorParams& actuators, const SafetyFilterParams& params,
               const ActuatorUncertainty& uncertainty = {});

  /// Filters `q_dot` (actuated joints) in place. `q` all joints, `kin` its kinematics, J_G the
  /// TCP Jacobian, N the projector onto its null space. `limit` applies the joint position and
  /// speed limits to a command. RT-safe: no allocation, nothing thrown.
  template <typename Limit>
  void Filter(const KinematicsData& kin, const std::vector<WatchedPair>& pairs, const std::vector<PairResult>& results,
              const Eigen::Ref<const Eigen::VectorXd>& q, const FilterJacobian& J_G, const FilterMatrix& N, FilterVector* q_dot,
              Limit&& limit, SafetyFilterInfo* info) noexcept {
    Prepare(kin, pairs, results, q, J_G, info);
    Solve(J_G, N, q_dot, info);
    limit(q_dot);
    if (!Satisfied(*q_dot, J_G, info->margin_brake)) {
      // The limits broke it: give up the task, brake and back away only.
      q_dot->setZero();
      ProjectAll(q_dot, J_G, nullptr, /*hard=*/true);
      limit(q_dot);
      info->safety_stop = true;
    }
    if (!q_dot->allFinite()) q_dot->setZero();
  }

  /// After Filter (the same cycle's constraints): true when `c`, sent now and followed by the
  /// gentle backup ramp, keeps every constraint. The controller uses it to check a smoother
  /// command before it prefers it. RT-safe.
  bool Admissible(const FilterVector& c, const FilterJacobian& J_G) noexcept;
  /// The same for the points within a margin only (the margin's speed bound left out): what a
  /// margin brake must keep. RT-safe.
  bool AdmissibleWithinMargins(const FilterVector& c, const FilterJacobian& J_G) noexcept;
  /// The last command sent one step down its own backup ramp (the TCP slowing at p_ddot_max;
  /// zero once that step reaches standstill). RT-safe.
  FilterVector BackupStep(const FilterJacobian& J_G) const noexcept;

  /// Every command actually sent (filtered or not, e.g. a stop ramp) must be recorded, once per
  /// control period: the filter's actuator model follows the crane with it. RT-safe.
  void Commit(const Eigen::Ref<const Eigen::VectorXd>& u) noexcept;
  void Reset() noexcept;

  /// Joint displacement from now to standstill for command c sent now and the backup after it
  /// (ramped: ramp_time > 0; zero at once: 0), at the checkpoints, by plant `model` (0: the
  /// actuator model; 1, 2: the uncertainty's extremes, when stated); returns their count.
  /// Exposed for tests. RT-safe.
  int PredictStop(const FilterVector& c, double ramp_time, std::array<FilterVector, kMaxCheckpoints>* out, int model = 0) const noexcept;
  /// Predicted joint speeds (the actuator model's state).
  const FilterVector& predicted_velocity() const { return v_[0]; }
  /// Plants each stop is predicted with: 1, or 3 with a stated uncertainty.
  int num_models() const { return num_models_; }

 private:
  void Prepare(const KinematicsData& kin, const std::vector<WatchedPair>& pairs, const std::vector<PairResult>& results,
               const Eigen::Ref<const Eigen::VectorXd>& q, const FilterJacobian& J_G, SafetyFilterInfo* info) noexcept;
  void Solve(const FilterJacobian& J_G, const FilterMatrix& N, FilterVector* q_dot, SafetyFilterInfo* info) noexcept;
  bool Satisfied(const FilterVector& c, const FilterJacobian& J_G, bool within_margins_only = false) noexcept;
  double RampTime(const FilterVector& c, const FilterJacobian& J_G) const noexcept;
  // Violations (m, > 0 violated) of every constraint for c; returns the largest.
  double Violations(const FilterVector& c, double ramp_time, std::array<double, kMaxConstraints>* e, double* corner_excess) noexcept;
  // One Newton-like pass set of projections; returns true when all are met.
  bool ProjectAll(FilterVector* c, const FilterJacobian& J_G, const FilterMatrix* N, bool hard) noexcept;

  const RobotModel* model_;
  ActuatorParams act_;
  SafetyFilterParams params_;
  int n_ = 0;
  FilterVector v_max_;
  // The plants predicted with: the actuator model, then the uncertainty's extremes; each one's
  // state (joint speeds) driven by the commands sent, newest first.
  static constexpr int kMaxModels = 3;
  std::array<ActuatorParams, kMaxModels> models_;
  int num_models_ = 1;
  std::array<FilterVector, kMaxModels> v_;
  double max_delay_ = 0, max_time_constant_ = 0;  // s, the largest over the plants
  static constexpr int kHistory = 32;
  std::array<FilterVector, kHistory> sent_;
  int sent_count_ = 0;

  // This cycle's constraints: separation gradient g, allowed approach m, swing lever r and its
  // direction terms.
  std::array<FilterVector, kMaxConstraints> g_;
  std::array<double, kMaxConstraints> slack_;    // d − d_safe (the swing is taken off per candidate)
  std::array<SwingAllowance, kMaxConstraints> swing_;  // each point's swing terms (zero: not swinging)
  int m_ = 0;
  // Links beyond their margin: corner Jacobians and the distance they may travel.
  struct Corner {
    FilterJacobian J;
    double allowed = 0;
    double lever = 0;  // m below the swing hinge (0: not swinging)
  };
  static constexpr int kMaxCorners = 64;
  std::array<Corner, kMaxCorners> corners_;
  int num_corners_ = 0;
  std::vector<std::array<Eigen::Vector3d, 8>> link_corners_;  // per model link, in L (empty mesh: none)
  std::vector<bool> swinging_;  // links under the first passive joint
  double omega_ = 1;            // √(g/L), L the longest pendulum (the largest amplitude for an energy)
  double omega_L_ = 1;          // ω·L = √(gL), L the shortest pendulum (the most a speed change excites)
  double swing_A_ = 0;          // energy amplitude, rad
  double tcp_speed_ = 0;        // |J_G v| now
  double last_tcp_command_speed_ = 0;  // |J_G c| of the candidate being checked
  Eigen::Vector3d beta_last_ = Eigen::Vector3d::Zero();
  bool has_beta_ = false;
  mutable std::array<FilterVector, kMaxCheckpoints> scratch_;
  int hinge_joint_ = -1;
};

}  // namespace craneguard
