#pragma once
/// @file
/// The C++ client of the collision server: sends joint states and scans, receives distance
/// reports and status. A query blocks for at most the timeout and reports `lost_server` when
/// no answer came; the next query simply tries again, so a restarted server is picked up
/// without any reconnect step (UDP has no connection to rebuild). Every datagram is MACed under
/// the client's key and every reply checked under it (message_auth.h): a reply that another
/// process forges, or an old one replayed, is discarded. A server that does not know this
/// client's session yet answers with a session challenge; the client adopts it and repeats the
/// request once, within the same timeout.

#include <chrono>
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include <vector>

#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/point_cloud.h"
#include "craneguard/server/message_auth.h"
#include "craneguard/server/protocol.h"

namespace craneguard {

struct ClientOptions {
  std::string address = "127.0.0.1";
  int port = 47800;
  double timeout = 0.02;  ///< s to wait for a reply before reporting lost_server
  ClientKey key;          ///< required: the client's key (LoadKeyFile), known to the server's config
};

/// "host:port" → options (timeout and key left unset). @throws LoadError naming the text.
ClientOptions ParseServerAddress(const std::string& text);

class ServerClient {
 public:
  /// Opens the socket. @throws LoadError naming the address when it is not an IPv4 address, or
  /// when options.key is not set.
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

  /// Sends a scan batch as a scanner gave it (a collision server with a live map merges it):
  /// each scan line's returns from that line's origin, and its no-return beams as free beams up
  /// to their known free range, or `free_range` (m; 0: not sent). `sample_age`: s since the
  /// batch was taken; each chunk carries that plus the time spent sending. Waits until the
  /// server has queued it; returns the last state as SendEnvironment. Not real-time.
  protocol::AckState SendScan(const Scan& scan, double sample_age, double free_range, double timeout = 5.0);

  /// Sends raw bytes to the server (tests and tools that probe its input handling).
  bool SendRaw(const uint8_t* data, std::size_t size) noexcept;
  /// Seals an encoded datagram of `size` bytes under the client's key and sends it.
  bool SendSealed(uint8_t* data, std::size_t size) noexcept;
  /// The next request header: this client's session, key id, next sequence, the server's session.
  protocol::Header NextHeader(protocol::MessageType type) noexcept;

  double last_round_trip() const { return last_round_trip_; }
  ///< s, of the last answered request
  uint64_t timeouts() const { return timeouts_; }
  uint64_t discarded() const { return discarded_; }  ///< late, foreign, forged or malformed datagrams dropped
  uint64_t challenges() const { return challenges_; }  ///< session challenges answered
  uint32_t session() const { return session_; }
  uint32_t server_session() const { return server_session_; }  ///< 0 until the server was heard
  const ClientOptions& options() const { return options_; }

 private:
  struct ChunkSpec {  // one chunk of an update: its origin, kind and points (not owned)
    Eigen::Vector3d origin_W = Eigen::Vector3d::Zero();
    protocol::ChunkKind kind = protocol::ChunkKind::kReturns;
    const float* xyz = nullptr;
    uint32_t num_points = 0;
  };
  protocol::AckState SendChunks(const std::vector<ChunkSpec>& chunks, protocol::ChunkMode mode, double sample_age, double timeout);
  enum class Awaited { kAnswer, kChallenged, kTimeout };
  /// Waits until `deadline` for an authentic reply of `type` answering the request `sequence`
  /// (for acks, which do not echo it: any ack), payload decoded by the caller; or for the
  /// server's session challenge to that request, which it adopts.
  Awaited Await(protocol::MessageType type, uint64_t sequence, std::chrono::steady_clock::time_point deadline, const uint8_t** payload,
                std::size_t* size) noexcept;
  /// Encodes (encode(header) → size in out_), seals, sends and waits for the report; repeats
  /// once after a session challenge.
  template <typename Encode>
  uint32_t Exchange(protocol::MessageType type, Encode encode, protocol::DistanceReport* report) noexcept;

  ClientOptions options_;
  int socket_ = -1;
  uint32_t session_ = 0;
  uint64_t sequence_ = 0;
  uint32_t next_update_ = 1;
  double last_round_trip_ = 0;
  uint64_t timeouts_ = 0, discarded_ = 0, challenges_ = 0;
  uint32_t server_session_ = 0;
  protocol::JointState joint_;
  alignas(8) uint8_t out_[protocol::kMaxDatagram];
  alignas(8) uint8_t in_[protocol::kMaxDatagram];
};

/// Nanoseconds on the steady clock (the clock of send times).
uint64_t SteadyNanoseconds() noexcept;

}  // namespace craneguard
