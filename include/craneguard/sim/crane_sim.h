#pragma once
/// @file
/// A simulated hydraulic crane: valve commands drive each actuated joint through a command
/// delay, a deadband, a first-order lag and rate and speed limits (control/actuator_model.h);
/// the grabber swings as a damped two-axis pendulum under the TCP, driven by the TCP's
/// acceleration. The controller sees q (passive angles included) as sensor readings.

#include <array>
#include <string>

#include <Eigen/Core>

#include "craneguard/control/actuator_model.h"
#include "craneguard/kinematics/kinematics.h"

namespace craneguard {

class CraneSim;

/// Called after every integration step (a judge that must see every step, not every cycle).
class SimStepObserver {
 public:
  virtual ~SimStepObserver() = default;
  virtual void OnStep(const CraneSim& sim) = 0;
};

class CraneSim {
 public:
  /// Commands that can be in flight at once (delay / control period); more are applied early.
  static constexpr int kMaxInFlight = 64;

  /// Starts at rest at q0 (passive angles are set to hang plumb).
  CraneSim(const RobotModel& model, const Eigen::VectorXd& q0, ActuatorParams params);

  /// Advances by `duration` seconds with the valve command u (actuated joint speeds, rad/s or
  /// m/s), which reaches the valves command_delay later. `observer`, when set, sees every
  /// integration step. No allocation.
  void Advance(const Eigen::Ref<const Eigen::VectorXd>& u, double duration, SimStepObserver* observer = nullptr) noexcept;

  /// Sensor readings: all joints (actuated and passive).
  const Eigen::VectorXd& q() const { return q_; }
  /// Actual actuated joint speeds.
  const Eigen::VectorXd& q_dot() const { return v_; }
  double time() const { return t_; }
  /// World tilt of the grabber in the boom's vertical plane and across it (rad).
  double swing_pitch() const { return beta_p_; }
  double swing_roll() const { return beta_r_; }
  /// Arrivals at an actuated joint's end stop faster than kEndStopImpactFraction of the joint's
  /// top speed: the cylinder's end cushioning is built for a crawl, not for full flow. The
  /// simulated joint stops at its limit in one step; this says how hard it hit.
  struct EndStopImpacts {
    int count = 0;
    double worst_fraction = 0;  ///< the fastest arrival's speed over the joint's top speed
    int worst_joint = -1;       ///< model joint index of it
    double worst_t = 0;         ///< s
  };
  static constexpr double kEndStopImpactFraction = 0.05;
  const EndStopImpacts& end_stop_impacts() const { return impacts_; }
  /// The TCP's acceleration in W over the last step, m/s².
  const Eigen::Vector3d& tcp_acceleration() const { return a_tcp_; }
  const RobotModel& model() const { return *model_; }
  const ActuatorParams& params() const { return params_; }

 private:
  void UpdatePassiveJoints() noexcept;
  const RobotModel* model_;
  ActuatorParams params_;
  Eigen::VectorXd q_, v_, v_max_, lo_, hi_;
  Eigen::VectorXd active_u_;
  // The delay line: commands with the time they reach the valves, oldest first (a ring).
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 8, 1>, kMaxInFlight> queue_u_;
  std::array<double, kMaxInFlight> queue_at_{};
  int queue_head_ = 0, queue_size_ = 0;
  double t_ = 0;
  KinematicsData kin_;
  Eigen::Matrix3Xd J_G_;
  Eigen::Vector3d v_tcp_prev_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_tcp_ = Eigen::Vector3d::Zero();
  double beta_p_ = 0, beta_p_dot_ = 0, beta_r_ = 0, beta_r_dot_ = 0;
  EndStopImpacts impacts_;
  void NoteEndStop(int joint, double speed) noexcept;
  int pitch_q_ = -1, roll_q_ = -1;
};

}  // namespace craneguard
