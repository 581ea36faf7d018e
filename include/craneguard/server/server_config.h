#pragma once
/// @file
/// The collision server's configuration (configs/*.yaml): which scenario's world it serves (the
/// crane model, the environment, the backend and the collision rules), where it listens, the
/// safety limits, and the optional diverse-redundant monitor.

#include <cstddef>
#include <limits>
#include <string>

#include "craneguard/distance/backend_config.h"
#include "craneguard/sim/scenario.h"

namespace craneguard {

struct ServerLimits {
  double joint_max_age = 0.05;       ///< s: older joint data gives stale_joints
  double environment_max_age = 0.0;  ///< s: an older environment gives stale_environment; 0 = never
  double query_deadline = 0.008;     ///< s: a slower query gives deadline_missed
  /// m: a pair whose certified clearance lower bound is below this (or has none) gives
  /// clearance_low; -inf (the default) = off.
  double min_clearance = -std::numeric_limits<double>::infinity();
};

/// A second, different backend on the same pairs: each cycle it answers 1/every of the pairs, so
/// every pair is cross-checked once per `every` cycles (the monitor period) within the cycle budget.
struct MonitorConfig {
  bool enabled = false;
  BackendConfig distance;  ///< its backend and options
  int every = 1;           ///< cycles per monitor period
  double bound = 1e-6;     ///< m: the stated accuracy of the pair; beyond it the two disagree
};

struct ServerConfig {
  std::string file;
  std::string address = "127.0.0.1";
  int port = 47800;  ///< 0: any free port (printed at start)
  Scenario scenario;
  ServerLimits limits;
  MonitorConfig monitor;
  int max_clients = 32;                      ///< senders tracked for replay detection
  std::size_t max_update_points = 2000000;   ///< points in one environment update
  /// Rejected datagrams are logged once each for the first `log_first` of a reason, then once
  /// every `log_every`, so a flood cannot flood the log.
  int log_first = 10;
  int log_every = 1000;

  /// @throws LoadError naming the file and key.
  static ServerConfig Load(const std::string& path);
};

}  // namespace craneguard
