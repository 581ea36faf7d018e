#pragma once
/// @file
/// The collision server's configuration (configs/*.yaml): which scenario's world it serves (the
/// crane model, the environment, the backend and the collision rules), where it listens, the
/// safety limits, and the optional diverse-redundant monitor.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "craneguard/distance/backend_config.h"
#include "craneguard/server/message_auth.h"
#include "craneguard/sim/scenario.h"

namespace craneguard {

struct ServerLimits {
  double joint_max_age = 0.05;       ///< s: older joint data gives stale_joints
  /// rad or m beyond the model's joint limits that a joint state may read (sensor tolerance);
  /// further out it is invalid_joints (stop). In [0, 1].
  double joint_limit_tolerance = 0.01;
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

/// What a client may send. Every role may ask for the status.
enum ClientRole : uint32_t {
  kRoleJointSensor = 1u << 0,  ///< joint states (type 1)
  kRoleController = 1u << 1,   ///< report requests (type 2)
  kRoleScanner = 1u << 2,      ///< environment chunks (type 4)
};

/// One entry of `server.clients`.
struct ClientConfig {
  std::string name;   ///< for logs and the status
  uint32_t roles = 0; ///< ClientRole bits
  ClientKey key;      ///< from its key_file
};

struct ServerConfig {
  std::string file;
  std::string address = "127.0.0.1";
  int port = 47800;  ///< 0: any free port (printed at start)
  Scenario scenario;
  ServerLimits limits;
  MonitorConfig monitor;
  /// Who may talk to the server (at most kMaxClients): a datagram under any other key is dropped.
  std::vector<ClientConfig> clients;
  static constexpr std::size_t kMaxClients = 256;
  std::size_t max_update_points = 2000000;   ///< points in one environment update, [1, 10^7]
  /// Points the environment may hold after a merge, [1, 10^7]: an update that would exceed it is
  /// rejected and the environment stays as it was, so repeated merges cannot grow it unbounded.
  std::size_t max_environment_points = 300000;
  /// Rejected datagrams are logged once each for the first `log_first` of a reason, then once
  /// every `log_every`, so a flood cannot flood the log.
  int log_first = 10;
  int log_every = 1000;

  /// @throws LoadError naming the file and key.
  static ServerConfig Load(const std::string& path);
};

}  // namespace craneguard
