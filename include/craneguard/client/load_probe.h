#pragma once
/// @file
/// Measures a collision server under load: back-to-back joint-state requests from one client,
/// each waiting for its report, with round-trip statistics.

#include <cstdint>
#include <vector>

#include "craneguard/client/server_client.h"

namespace craneguard {

struct LoadResult {
  uint64_t sent = 0;
  uint64_t answered = 0;
  uint64_t lost = 0;           ///< requests without a report within the client's timeout
  uint64_t flagged = 0;        ///< reports with a safety flag set
  double seconds = 0;          ///< wall time of the whole run
  std::vector<double> round_trip;  ///< s, per answered request
  double rate() const { return seconds > 0 ? static_cast<double>(answered) / seconds : 0; }
};

/// Sends up to `requests` joint states q (stopping early after `max_seconds`).
LoadResult RunLoad(ServerClient* client, const Eigen::VectorXd& q, uint64_t requests, double max_seconds);

}  // namespace craneguard
