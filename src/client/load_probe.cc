#include "craneguard/client/load_probe.h"

#include <chrono>
#include <memory>

namespace craneguard {

LoadResult RunLoad(ServerClient* client, const Eigen::VectorXd& q, uint64_t requests, double max_seconds) {
  LoadResult result;
  result.round_trip.reserve(requests);
  auto report = std::make_unique<protocol::DistanceReport>();
  const auto start = std::chrono::steady_clock::now();
  const auto stop = start + std::chrono::duration<double>(max_seconds);
  while (result.sent < requests) {
    if (std::chrono::steady_clock::now() > stop) break;
    ++result.sent;
    const uint32_t flags = client->Query(q, 0.0, report.get());
    if (flags & protocol::kLostServer) {
      ++result.lost;
      continue;
    }
    ++result.answered;
    if (flags) ++result.flagged;
    result.round_trip.push_back(client->last_round_trip());
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace craneguard
