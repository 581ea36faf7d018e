#pragma once
/// @file
/// The C++ client of the collision server: sends joint states and scans, receives distance
/// reports and status. A query blocks for at most the timeout and reports `lost_server` when
/// no answer came; the next query simply tries again, so a restarted server is picked up
/// without any reconnect step (UDP has no connection to rebuild).

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "craneguard/geometry/point_cloud.h"
#include "craneguard/server/protocol.h"

namespace craneguard {

struct ClientOptions {
  std::string address = "127.0.0.1";
  int port = 47800;
  double timeout = 0.02;  ///< s to wait for a reply before reporting lost_server
};

/// "host:port" → options (timeout left at its default). @throws LoadError naming the text.
ClientOptions ParseServerAddress(const std::string& text);

class ServerClient {
 public:
  /// Opens the socket. @throws LoadError naming the address when it is not an IPv4 address.
  explicit ServerClient(const ClientOptions& options);
  ~ServerClient();
  ServerClient(const ServerClient&) = delete;
  ServerClient& operator=(const ServerClient&) = delete;

  /// Sends q (all joints of the model, actuated and passive) read `sample_age` s ago and waits
  /// for its report. Returns the report's safety flags, or kLostServer when none came in time.
  /// No allocation, no exception.
  uint32_t Query(const Eigen::Ref<const Eigen::VectorXd>& q, double sample_age, protocol::DistanceReport* report) noexcept;
  /// A report from the latest joint state the server holds (sent by anyone).
  uint32_t RequestReport(protocol::DistanceReport* report) noexcept;
  /// False when no status came in time.
  bool GetStatus(protocol::StatusReply* status) noexcept;

  /// Sends a scan's points (W) seen from `origin_W` in chunks and waits until the server has
  /// queued the update for building; resends what was lost. Returns the last state (kQueued on
  /// success; kRejected, kBusy, or kReceiving when it timed out). Not real-time.
  protocol::AckState SendEnvironment(const PointCloud& points_W, const Eigen::Vector3d& origin_W, protocol::ChunkMode mode,
                                     int points_per_chunk = 1000, double timeout = 5.0);

  /// Sends raw bytes to the server (tests and tools that probe its input handling).
  bool SendRaw(const uint8_t* data, std::size_t size) noexcept;

  double last_round_trip() const { return last_round_trip_; }  ///< s, of the last answered request
  uint64_t timeouts() const { return timeouts_; }
  uint64_t discarded() const { return discarded_; }  ///< late, foreign or malformed datagrams dropped
  const ClientOptions& options() const { return options_; }

 private:
  protocol::Header NextHeader(protocol::MessageType type) noexcept;
  /// Waits for a reply of `type` answering `sequence`; payload decoded by the caller.
  bool Await(protocol::MessageType type, uint64_t sequence, double timeout, const uint8_t** payload, std::size_t* size) noexcept;
  bool AwaitReport(uint64_t sequence, protocol::DistanceReport* report) noexcept;
  /// Sends the `size` bytes in out_ and waits for the report answering `sequence`.
  uint32_t Exchange(uint64_t sequence, std::size_t size, protocol::DistanceReport* report) noexcept;

  ClientOptions options_;
  int socket_ = -1;
  uint32_t session_ = 0;
  uint64_t sequence_ = 0;
  uint32_t next_update_ = 1;
  double last_round_trip_ = 0;
  uint64_t timeouts_ = 0, discarded_ = 0;
  protocol::JointState joint_;
  alignas(8) uint8_t out_[protocol::kMaxDatagram];
  alignas(8) uint8_t in_[protocol::kMaxDatagram];
};

/// Nanoseconds on the steady clock (the clock of send times).
uint64_t SteadyNanoseconds() noexcept;

}  // namespace craneguard
