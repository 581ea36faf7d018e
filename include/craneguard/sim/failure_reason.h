#pragma once
/// @file
/// Why a goal was missed, told from the logged motion (reusable by sweeps and campaigns): the
/// crane's TCP path in the last seconds of the attempt, what the commands and the safety filter
/// did, and whether the goal itself can be reached.

#include <string>
#include <vector>

#include <Eigen/Core>

namespace craneguard {

enum class FailureReason {
  kNone,             ///< the goal was reached
  kLocalMinimum,     ///< at rest away from the goal, nothing holding it but the potential field
  kOscillating,      ///< moving back and forth without net progress
  kDeadband,         ///< the commands stay inside the valves' uncompensated deadband
  kGoalUnreachable,  ///< the goal lies inside an obstacle or unknown space, at the mapped volume's boundary, or out of reach
  kSafetyFilter,     ///< held by the safety filter (it would not let the crane approach further)
  kTooSlow,          ///< still making progress when the time ran out
  kUntrustedData,    ///< stopped (ramped down) because the distance data could not be trusted
  kProtectiveStop,   ///< stopped for speed and separation: something arrived within the people separation
};

/// "stalled in a local minimum", "oscillating", "held by the deadband", "goal unreachable (out
/// of reach, inside an obstacle or unknown space, or at the mapped volume's boundary)", "stopped by the safety filter", "too slow",
/// "stopped: distance data untrusted", "protective stop: something arrived within the people
/// separation", or "" for kNone.
const char* ToString(FailureReason reason);
/// A short identifier for tables and CSV: "local_minimum", "oscillating", "deadband", …
const char* ShortName(FailureReason reason);

/// One control cycle as the classifier sees it.
struct MotionSample {
  Eigen::Vector3d p_WG = Eigen::Vector3d::Zero();  ///< TCP, m
  bool filter_changed = false;   ///< the safety filter changed the command
  bool filter_stop = false;      ///< the safety filter dropped the task
  bool in_deadband = false;      ///< every non-zero command was inside the uncompensated deadband
  bool untrusted = false;        ///< the cycle ramped down for untrusted data
  bool protective_stop = false;  ///< the cycle ramped down for the people separation
};

struct FailureContext {
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
  double control_period = 0.01;   ///< s
  double window = 5.0;            ///< s of the attempt's end that are examined
  bool goal_unreachable = false;  ///< established beforehand (goal inside obstacle/unknown, out of reach)
};

/// Classifies a missed goal from the samples of its attempt (oldest first).
FailureReason ClassifyFailure(const std::vector<MotionSample>& samples, const FailureContext& context);

}  // namespace craneguard
