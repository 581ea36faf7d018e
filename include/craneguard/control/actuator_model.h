#pragma once
/// @file
/// The hydraulic actuator model shared by the simulator (which integrates it) and the safety
/// filter (which predicts stops with it): per actuated joint a command delay, a valve deadband
/// (optionally compensated by the valve driver), a first-order lag of the joint speed behind the
/// valve flow, an acceleration limit and a speed limit. One set of equations, so the filter's
/// prediction and the simulated crane cannot drift apart.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace craneguard {

struct ActuatorParams {
  double time_constant = 0.12;  ///< s, first-order lag of joint speed behind the command
  double deadband = 0.05;       ///< fraction of max speed below which the valve passes no flow
  bool deadband_compensation = true;  ///< the valve driver adds the deadband to non-zero commands
  double max_acceleration_factor = 2.0;  ///< 1/s: |q̈| ≤ factor · max speed
  double command_delay = 0.01;  ///< s, from the controller's output to the valve, [0, 0.2]
  double step = 0.001;          ///< s, integration step (finer than the control period)
  /// Pendulum: length to the grabber's centre of mass and damping ratio of the swing.
  double pendulum_length = 0.6;
  double pendulum_damping = 0.15;
  /// The deadband the valve driver adds to non-zero commands (with deadband_compensation), when it
  /// is not the valve's own: a plant whose valves differ from the model the driver was set up with
  /// (a scenario's `plant:`, the safety filter's uncertain plants). NaN: `deadband` itself.
  double driver_deadband = std::numeric_limits<double>::quiet_NaN();

  /// @throws LoadError naming `where` and the key.
  void Validate(const std::string& where) const;
};

/// @throws LoadError naming file and key.
ActuatorParams LoadActuatorParams(const std::string& yaml_file, const std::string& section = "actuators");
/// The same with `defaults` for the keys the section does not give (a scenario's `plant:` starts
/// from its `actuators:`). @throws LoadError naming file and key.
ActuatorParams LoadActuatorParams(const std::string& yaml_file, const std::string& section, const ActuatorParams& defaults);

/// The flow (joint speed the valve asks for) that a command produces: clamped to ±v_max, through
/// the deadband (a command below deadband·v_max passes nothing unless the driver compensates by
/// adding the deadband to every non-zero command). |flow| ≤ |command| and the sign is kept when
/// the driver compensates the valve's own deadband; a driver set up for a larger one than the
/// valve has passes more (at most (driver − valve)·v_max/(1 − valve) more).
inline double ValveFlow(double command, double v_max, const ActuatorParams& p) noexcept {
  double cmd = std::clamp(command, -v_max, v_max);
  const double db = p.deadband * v_max;
  const double added = std::isnan(p.driver_deadband) ? p.deadband : p.driver_deadband;
  if (p.deadband_compensation && std::abs(cmd) > 1e-9) cmd = std::copysign(added * v_max + std::abs(cmd) * (1.0 - added), cmd);
  return std::abs(cmd) <= db ? 0.0 : std::copysign(std::abs(cmd) - db, cmd) / (1.0 - p.deadband);
}

/// One integration step of a joint's speed v towards `flow`: first-order lag with time constant
/// τ, acceleration limited to factor·v_max, speed limited to v_max.
inline double LagStep(double v, double flow, double v_max, double dt, const ActuatorParams& p) noexcept {
  const double a_max = p.max_acceleration_factor * v_max;
  const double acc = std::clamp((flow - v) / p.time_constant, -a_max, a_max);
  return std::clamp(v + acc * dt, -v_max, v_max);
}

}  // namespace craneguard
