#pragma once
/// @file
/// A simulated hydraulic crane: valve commands drive each actuated joint through a deadband, a
/// first-order lag and rate and speed limits; the grabber swings as a damped two-axis pendulum
/// under the TCP, driven by the TCP's acceleration. The controller sees q (passive angles
/// included) as sensor readings.

#include <string>

#include <Eigen/Core>

#include "craneguard/kinematics/kinematics.h"

namespace craneguard {

struct ActuatorParams {
  double time_constant = 0.12;  ///< s, first-order lag of joint speed behind the command
  double deadband = 0.05;       ///< fraction of max speed below which the valve passes no flow
  bool deadband_compensation = true;  ///< the valve driver adds the deadband to non-zero commands
  double max_acceleration_factor = 2.0;  ///< 1/s: |q̈| ≤ factor · max speed
  double command_delay = 0.01;  ///< s, from the controller's output to the valve
  double step = 0.001;          ///< s, integration step (finer than the control period)
  /// Pendulum: length to the grabber's centre of mass and damping ratio of the swing.
  double pendulum_length = 0.6;
  double pendulum_damping = 0.15;

  /// @throws LoadError naming `where` and the key.
  void Validate(const std::string& where) const;
};

/// @throws LoadError naming file and key.
ActuatorParams LoadActuatorParams(const std::string& yaml_file, const std::string& section = "actuators");

class CraneSim {
 public:
  /// Starts at rest at q0 (passive angles are set to hang plumb).
  CraneSim(const RobotModel& model, const Eigen::VectorXd& q0, ActuatorParams params);

  /// Advances by `duration` seconds with the valve command u (actuated joint speeds, rad/s or
  /// m/s). RT-friendly: no allocation.
  void Advance(const Eigen::Ref<const Eigen::VectorXd>& u, double duration) noexcept;

  /// Sensor readings: all joints (actuated and passive).
  const Eigen::VectorXd& q() const { return q_; }
  /// Actual actuated joint speeds.
  const Eigen::VectorXd& q_dot() const { return v_; }
  double time() const { return t_; }
  /// World tilt of the grabber in the boom's vertical plane and across it (rad).
  double swing_pitch() const { return beta_p_; }
  double swing_roll() const { return beta_r_; }

 private:
  void UpdatePassiveJoints() noexcept;
  const RobotModel* model_;
  ActuatorParams params_;
  Eigen::VectorXd q_, v_, v_max_, lo_, hi_;
  Eigen::VectorXd pending_u_, active_u_;
  double pending_at_ = 0;
  bool has_pending_ = false;
  double t_ = 0;
  KinematicsData kin_;
  Eigen::Matrix3Xd J_G_;
  Eigen::Vector3d v_tcp_prev_ = Eigen::Vector3d::Zero();
  double beta_p_ = 0, beta_p_dot_ = 0, beta_r_ = 0, beta_r_dot_ = 0;
  int pitch_q_ = -1, roll_q_ = -1;
};

}  // namespace craneguard
