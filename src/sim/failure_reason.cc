#include "craneguard/sim/failure_reason.h"

#include <algorithm>

namespace craneguard {

const char* ToString(FailureReason reason) {
  switch (reason) {
    case FailureReason::kNone: return "";
    case FailureReason::kLocalMinimum: return "stalled in a local minimum";
    case FailureReason::kOscillating: return "oscillating";
    case FailureReason::kDeadband: return "held by the deadband";
    case FailureReason::kGoalUnreachable: return "goal unreachable (out of reach, inside an obstacle or unknown space, or at the mapped volume's boundary)";
    case FailureReason::kSafetyFilter: return "stopped by the safety filter";
    case FailureReason::kTooSlow: return "too slow";
    case FailureReason::kUntrustedData: return "stopped: distance data untrusted";
    case FailureReason::kProtectiveStop: return "protective stop: something arrived within the people separation";
  }
  return "?";
}

const char* ShortName(FailureReason reason) {
  switch (reason) {
    case FailureReason::kNone: return "none";
    case FailureReason::kLocalMinimum: return "local_minimum";
    case FailureReason::kOscillating: return "oscillating";
    case FailureReason::kDeadband: return "deadband";
    case FailureReason::kGoalUnreachable: return "unreachable";
    case FailureReason::kSafetyFilter: return "safety_filter";
    case FailureReason::kTooSlow: return "too_slow";
    case FailureReason::kUntrustedData: return "untrusted_data";
    case FailureReason::kProtectiveStop: return "protective_stop";
  }
  return "?";
}

FailureReason ClassifyFailure(const std::vector<MotionSample>& samples, const FailureContext& c) {
  if (c.goal_unreachable) return FailureReason::kGoalUnreachable;
  if (samples.empty()) return FailureReason::kTooSlow;
  const std::size_t n = std::min(samples.size(), static_cast<std::size_t>(std::max(1.0, c.window / c.control_period)));
  const std::size_t first = samples.size() - n;
  double path = 0;
  int filter = 0, stops = 0, deadband = 0, untrusted = 0, protective = 0;
  for (std::size_t i = first; i < samples.size(); ++i) {
    if (i > first) path += (samples[i].p_WG - samples[i - 1].p_WG).norm();
    filter += samples[i].filter_changed || samples[i].filter_stop;
    stops += samples[i].filter_stop;
    deadband += samples[i].in_deadband;
    untrusted += samples[i].untrusted;
    protective += samples[i].protective_stop;
  }
  const double displacement = (samples.back().p_WG - samples[first].p_WG).norm();
  // Progress toward the goal over the window (m): what "too slow" needs.
  const double progress = (samples[first].p_WG - c.goal).norm() - (samples.back().p_WG - c.goal).norm();
  const double share = 1.0 / static_cast<double>(n);
  if (untrusted * share > 0.5) return FailureReason::kUntrustedData;
  if (protective * share > 0.5) return FailureReason::kProtectiveStop;
  if (path > 0.2 && displacement < 0.3 * path) return FailureReason::kOscillating;
  if (progress > 0.05) return FailureReason::kTooSlow;
  // At rest (or creeping without progress): what holds it? A filter that commands a stop holds
  // it; a filter that only slows the command does not, when the valves then turn what is left of
  // the command into nothing: that is the deadband (and compensating it is the cure).
  if (stops * share > 0.5) return FailureReason::kSafetyFilter;
  if (deadband * share > 0.5) return FailureReason::kDeadband;
  if (filter * share > 0.5) return FailureReason::kSafetyFilter;
  return FailureReason::kLocalMinimum;
}

}  // namespace craneguard
