#pragma once
/// @file
/// What the safety filter is told about how far the real crane's hydraulics may differ from its
/// actuator model (control/actuator_model.h): a closed range per parameter, each containing the
/// model's own value. A real crane's lag, delay, deadband and acceleration are known within
/// tolerances and drift with oil temperature and load; the filter keeps d_safe for every plant
/// inside the box by predicting each stop with the box's two extreme plants (Extremes) as well as
/// the model, and taking the worst (docs/safety_filter.md, "A plant that differs from the model").

#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "craneguard/control/actuator_model.h"

namespace craneguard {

/// A closed interval [lo, hi]; NaN bounds: not stated (the model's value only).
struct ParamRange {
  double lo = std::numeric_limits<double>::quiet_NaN();
  double hi = std::numeric_limits<double>::quiet_NaN();
  bool stated() const { return !std::isnan(lo); }
  bool Contains(double v) const { return !stated() || (v >= lo && v <= hi); }
  bool operator==(const ParamRange& o) const {
    return (lo == o.lo || (std::isnan(lo) && std::isnan(o.lo))) && (hi == o.hi || (std::isnan(hi) && std::isnan(o.hi)));
  }
};

struct ActuatorUncertainty {
  ParamRange time_constant;            ///< s, the first-order lag
  ParamRange command_delay;            ///< s, controller output to valve
  ParamRange deadband;                 ///< fraction of the top speed (the driver still compensates the model's)
  ParamRange max_acceleration_factor;  ///< 1/s
  ParamRange pendulum_damping;         ///< damping ratio of the grabber's swing (the swing bound holds for any ≥ 0)
  ParamRange pendulum_length;          ///< m, to the grabber's centre of mass

  /// True when any range is stated: the filter then predicts with the extremes too.
  bool stated() const {
    return time_constant.stated() || command_delay.stated() || deadband.stated() || max_acceleration_factor.stated() ||
           pendulum_damping.stated() || pendulum_length.stated();
  }
  /// Whether every parameter of `plant` lies in its range (an unstated range: equal to the model's).
  bool Contains(const ActuatorParams& model, const ActuatorParams& plant) const;

  /// The two plants at the box's extremes, with `model`'s other values: [0] the one that travels
  /// farthest before it stops (the longest delay and lag, the smallest acceleration limit, the
  /// smallest deadband: with the driver compensating the model's deadband, a smaller one passes
  /// more flow), [1] the one that travels least (the opposite ends: what a recovery can count on).
  std::array<ActuatorParams, 2> Extremes(const ActuatorParams& model) const;

  /// The plant at corner `mask` of the box (bit k set: parameter k at its high end, in the order
  /// of the fields above); unstated ranges keep the model's value. For tests and campaigns.
  ActuatorParams Corner(const ActuatorParams& model, unsigned mask) const;
  static constexpr int kParameters = 6;

  /// The largest value of each range (or the model's): the stopping-time terms a caller outside
  /// the filter needs (the people separation's stopping time, the end stops' reach).
  double MaxTimeConstant(const ActuatorParams& model) const { return time_constant.stated() ? time_constant.hi : model.time_constant; }
  double MaxCommandDelay(const ActuatorParams& model) const { return command_delay.stated() ? command_delay.hi : model.command_delay; }

  /// @throws LoadError naming `where` and the key: a range lo > hi, outside the parameter's valid
  /// range (ActuatorParams::Validate's), or not containing the model's value.
  void Validate(const std::string& where, const ActuatorParams& model) const;

  bool operator==(const ActuatorUncertainty& o) const {
    return time_constant == o.time_constant && command_delay == o.command_delay && deadband == o.deadband &&
           max_acceleration_factor == o.max_acceleration_factor && pendulum_damping == o.pendulum_damping &&
           pendulum_length == o.pendulum_length;
  }
};

/// Reads `section` (a map of key: [lo, hi]) of a YAML file around the actuator model `model`;
/// absent: nothing stated. @throws LoadError naming the file and key.
ActuatorUncertainty LoadActuatorUncertainty(const std::string& yaml_file, const ActuatorParams& model,
                                            const std::string& section = "actuator_uncertainty");

}  // namespace craneguard
