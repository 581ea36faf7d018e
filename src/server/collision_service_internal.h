#pragma once
// What the collision service's files share (collision_service.cc, request_handling.cc,
// chunk_assembly.cc, redundancy_monitor.cc, world_builder.cc, log_ring.cc): one environment
// version's worlds, and the small functions more than one of them uses.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>

#include "craneguard/server/collision_service.h"

namespace craneguard {

struct CollisionService::WorldSet {
  std::shared_ptr<const EnvironmentModel> environment;
  std::unique_ptr<CollisionWorld> world;
  std::unique_ptr<CollisionWorld> monitor;
  uint32_t version = 0;
  double data_time = 0;  // steady s when the newest data in it arrived
  // With a live map: scans merged into it so far, when each part of it was last observed (s
  // since the service started), and the separation check with the arrivals as this version has them.
  uint64_t scans = 0;
  ObservationTimes observed;
  std::unique_ptr<PeopleSeparation> people;
};

namespace internal {

// What a handler returns instead of a reply size when it did not answer.
inline constexpr std::size_t kBadPayload = static_cast<std::size_t>(-1);  // the payload did not decode

inline void FormatSender(uint64_t sender, char* out, std::size_t size) {
  std::snprintf(out, size, "%u.%u.%u.%u:%u", static_cast<unsigned>((sender >> 40) & 255), static_cast<unsigned>((sender >> 32) & 255),
                static_cast<unsigned>((sender >> 24) & 255), static_cast<unsigned>((sender >> 16) & 255),
                static_cast<unsigned>(sender & 0xffff));
}

inline double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace internal
}  // namespace craneguard
