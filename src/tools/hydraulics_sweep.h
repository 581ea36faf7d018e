#pragma once
// craneguard hydraulics SCENARIO...: the proof sweep over the crane's hydraulics (lag, deadband
// with and without compensation, acceleration limits, swing damping, command delay) on each
// scenario, judged by the strict judge. Reusable: a grid of variants, one run per variant, one
// row per run, a table per scenario.

#include <string>
#include <vector>

#include "craneguard/sim/scenario.h"

namespace craneguard::tools {

struct HydraulicsVariant {
  double time_constant = 0.12;     ///< s
  double deadband = 0.05;          ///< fraction
  bool compensated = true;
  double acceleration_scale = 1.0; ///< × the scenario's max_acceleration_factor
  double pendulum_damping = 0.5;
  int delay_periods = 1;           ///< command delay in control periods
  /// The scenario's actuators with this variant applied.
  ActuatorParams Apply(const Scenario& s) const;
};

/// "proof" (both ends of lag and deadband ± compensation, each with the benign and the hardest
/// acceleration/damping/delay: 12), "corners" (every combination of the ranges' ends: 48),
/// "full" (the ranges at 3–4 levels: 540), "ci" (the hardest corner, compensated and not: 2).
std::vector<HydraulicsVariant> HydraulicsGrid(const std::string& levels);

struct HydraulicsRow {
  std::string scenario;
  HydraulicsVariant variant;
  int goals = 0, reached = 0;
  bool collided = false;
  FailureReason reason = FailureReason::kNone;
  double min_certified_clearance = 0;  ///< m, the controller's (backend) clearance
  double min_true_clearance = 0;       ///< m, the strict judge's signed clearance
  double deepest_penetration = 0;
  std::string deepest_pair;
  double peak_tcp_acceleration = 0;    ///< m/s², simulated crane
  double peak_swing = 0;               ///< rad
  int hard_brake_cycles = 0, accel_limit_breaks = 0, safety_stop_cycles = 0;
};

HydraulicsRow RunHydraulicsVariant(const Scenario& scenario, const Scene& scene, const EnvironmentModel& environment,
                                   const HydraulicsVariant& variant, bool safety_layer = true);



}  // namespace craneguard::tools
