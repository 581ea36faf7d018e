#pragma once
/// @file
/// The collision server's wire format (docs/protocol.md is the reference for implementers on
/// other platforms): little-endian, versioned, CRC-32 checked datagrams of a 32-byte header, a
/// payload and a 40-byte authentication trailer (key id, peer session, MAC). Encoding writes
/// into caller-owned buffers and decoding reads into caller-owned structs, so a control cycle
/// encodes and decodes without touching the heap. Encoders leave the MAC zero and the trailer's
/// ids as given in the Header: message_auth.h seals and verifies it. This file depends on
/// nothing but the standard library (and zlib's crc32), so the fuzzer builds it alone.

#include <array>
#include <cstddef>
#include <cstdint>

namespace craneguard::protocol {

inline constexpr uint32_t kMagic = 0x44524743;  // the bytes "CGRD"
/// 2: the authentication trailer; 3: pair records also carry the certified clearance lower
/// bound and its terms (96 bytes, was 88). Any other version is refused (kBadVersion, counted).
inline constexpr uint16_t kVersion = 4;
inline constexpr std::size_t kHeaderSize = 32;
/// After the payload: u32 key_id, u32 peer_session, then the 32-byte MAC (message_auth.h).
inline constexpr std::size_t kTrailerSize = 40;
inline constexpr std::size_t kMacSize = 32;
/// The largest datagram either side sends or accepts (a UDP payload over IPv4 is ≤ 65507).
inline constexpr std::size_t kMaxDatagram = 65000;
inline constexpr int kMaxPositions = 32;
inline constexpr int kMaxPairs = 256;
inline constexpr int kMaxChunkPoints = 4096;
/// s: the oldest a chunk's points may be when sent (an hour; older data is no map).
inline constexpr double kMaxSampleAge = 3600.0;
inline constexpr std::size_t kPairRecordSize = 104;
inline constexpr std::size_t kReportFixedSize = 80;

enum class MessageType : uint16_t {
  kJointState = 1,     ///< client → server: joint positions; answered by a distance report
  kReportRequest = 2,  ///< client → server: a report from the latest joint state the server holds
  kDistanceReport = 3, ///< server → client
  kEnvironmentChunk = 4,  ///< client → server: part of a new scan
  kEnvironmentAck = 5,    ///< server → client
  kStatusRequest = 6,     ///< client → server
  kStatusReply = 7,       ///< server → client
  /// server → client: "use my session and a sequence above this": the answer to an
  /// authenticated request that named another (or no) server session.
  kSessionChallenge = 8,
};

/// Safety flags of a report. Any flag set means "stop": the data cannot be trusted this cycle.
enum SafetyFlag : uint32_t {
  kStaleJoints = 1u << 0,       ///< the joint data used is older than the server's limit
  kStaleEnvironment = 1u << 1,  ///< the environment is older than the server's limit
  kDeadlineMissed = 1u << 2,    ///< the query took longer than the server's deadline
  kDisagreement = 1u << 3,      ///< the monitor backend disagrees beyond its bound on some pair
  kBackendError = 1u << 4,      ///< a pair's query failed (see the pair statuses)
  kInvalidJoints = 1u << 5,     ///< the joint vector was rejected (wrong size or not finite)
  kNoJoints = 1u << 6,          ///< no joint state has been received yet
  kBudgetExhausted = 1u << 7,   ///< a pair's query ran out of its work budget: its distance is a lower bound
  kClearanceLow = 1u << 8,      ///< a pair's certified clearance lower bound is below limits.min_clearance
  /// speed and separation: a watched link is (or was less than `people.resume_after` ago)
  /// within the separation of space where something arrived that a scan had seen empty
  kProtectiveStop = 1u << 9,
  kLostServer = 1u << 16,       ///< client side only: no reply within the timeout
};
/// "stale_joints,deadline_missed", or "ok" for 0. Writes at most `size` bytes including the NUL.
void FlagsToString(uint32_t flags, char* out, std::size_t size);

/// Why a datagram was rejected. Counted per reason by the server.
enum class Reject : uint8_t {
  kNone = 0,
  kTruncated,      ///< shorter than the header, or than its declared payload
  kOversized,      ///< longer than kMaxDatagram, or than the header declares (trailing bytes)
  kBadMagic,
  kBadVersion,
  kBadChecksum,
  kUnknownType,    ///< a type this side does not accept
  kBadPayload,     ///< the payload does not have the layout its type requires
  kReplayed,       ///< a sequence number not above the last one accepted with its key
  kUnknownKey,     ///< a key id no client of the server's configuration has
  kBadMac,         ///< the MAC does not match the datagram under its key: forged or modified
  kWrongRole,      ///< a message type the key's client may not send (its roles)
  kStaleSession,   ///< names another server session (a restart, or a replay from an earlier run): challenged
  kCount,
};
const char* ToString(Reject reason);

struct Header {
  uint16_t version = kVersion;
  MessageType type = MessageType::kJointState;
  uint32_t payload_size = 0;
  uint64_t sequence = 0;  ///< strictly increasing per session
  uint32_t session = 0;   ///< chosen at random by each sender at start
  uint32_t flags = 0;     ///< reserved, 0
  // The trailer (covered by the MAC):
  uint32_t key_id = 0;        ///< the client whose key MACs the datagram (requests and their replies)
  uint32_t peer_session = 0;  ///< the other side's session as last heard (0: none yet)
};

/// Type 8: the server's answer to an authenticated request with a stale server session.
struct SessionChallenge {
  uint64_t request_sequence = 0;  ///< the request answered
  uint64_t last_sequence = 0;     ///< the highest sequence the server accepted with this key
};

struct JointState {
  uint64_t send_time_ns = 0;  ///< sender's clock, echoed in the report (round-trip time)
  double sample_age = 0;      ///< s: how old the readings were when sent
  uint16_t num_positions = 0;
  std::array<double, kMaxPositions> q{};
};

struct TimeRequest {  ///< kReportRequest and kStatusRequest
  uint64_t send_time_ns = 0;
};

struct PairRecord {
  uint8_t status = 0;  ///< craneguard::DistanceStatus
  uint8_t flags = 0;   ///< bit 0: the monitor disagrees on this pair
  uint32_t clearance_terms = 0;  ///< craneguard::ClearanceTerm bits of the bound below
  double distance = 0;
  std::array<double, 3> p_WCa{}, p_WCb{}, nhat_BA_W{};
  double clearance_lower_bound = 0;  ///< m, certified lower bound on the true clearance; NaN: none
  /// s: the age of the newest scan data in the region link A is near (its box grown by the
  /// pair's margin); +inf: nothing there was ever observed; NaN: not an environment pair, or a
  /// server without a live map (environment_age says how old its one environment is)
  double data_age = 0;
};

struct DistanceReport {
  uint64_t request_sequence = 0;
  uint64_t request_send_time_ns = 0;
  uint32_t flags = 0;  ///< SafetyFlag bits
  uint32_t environment_version = 0;
  double joint_age = 0;        ///< s; NaN when no joint state was ever received
  double environment_age = 0;  ///< s
  double query_time = 0;       ///< s spent in the distance queries for this report
  uint64_t joint_sequence = 0; ///< sequence number of the joint state the report is for
  /// m: from the nearest watched link to the nearest space where something arrived; +inf: none
  /// (or no live map); the protective stop flag is set within `separation`
  double nearest_arrival = 0;
  double separation = 0;       ///< m, the separation the server keeps; NaN: none kept
  uint16_t num_pairs = 0;
  std::array<PairRecord, kMaxPairs> pairs{};
};

enum class ChunkMode : uint8_t { kMerge = 0, kReplace = 1 };
/// What a chunk's points are: returns, or the ends of beams that met nothing before them (no
/// echo within range, or a return the sender knows to be its own crane): free space up to them.
enum class ChunkKind : uint8_t { kReturns = 0, kFreeBeams = 1 };

struct EnvironmentChunk {
  uint32_t update_id = 0;
  uint16_t chunk_index = 0;
  uint16_t chunk_count = 0;
  ChunkMode mode = ChunkMode::kMerge;
  ChunkKind kind = ChunkKind::kReturns;
  std::array<double, 3> origin_W{};  ///< the scanner's optical centre for these points
  double sample_age = 0;             ///< s between taking these points and sending them, ≥ 0
  uint32_t num_points = 0;
  const uint8_t* points = nullptr;  ///< num_points × 3 float32 LE, pointing into the datagram
  /// Reads point i (no alignment assumed).
  void Point(uint32_t i, float* xyz) const;
};

enum class AckState : uint8_t { kReceiving = 0, kQueued = 1, kRejected = 2, kBusy = 3 };

struct EnvironmentAck {
  uint32_t update_id = 0;
  uint16_t chunks_received = 0;
  uint16_t chunk_count = 0;
  AckState state = AckState::kReceiving;
  uint32_t environment_version = 0;
};

/// Counter indices in a status reply.
enum class Counter : uint8_t {
  kDatagrams = 0,
  kReplies,
  kJointStates,
  kReportRequests,
  kEnvironmentChunks,
  kEnvironmentUpdates,
  kRejected,
  kInvalidJoints,
  kDeadlineMisses,
  kMonitorChecks,
  kDisagreements,
  kSendErrors,
  kProtectiveStops,  ///< protective stops begun (the flag set after being clear)
  kCount,
};
inline constexpr int kNumRejectReasons = static_cast<int>(Reject::kCount);

struct StatusReply {
  uint64_t request_sequence = 0;
  uint64_t request_send_time_ns = 0;
  double uptime = 0;  ///< s
  uint32_t flags = 0; ///< SafetyFlag bits as of now
  uint32_t environment_version = 0;
  double joint_age = 0;
  double environment_age = 0;
  double last_query_time = 0;
  double max_query_time = 0;
  std::array<uint64_t, static_cast<int>(Counter::kCount)> counters{};
  std::array<uint64_t, kNumRejectReasons> rejected{};  ///< by Reject reason
  uint16_t num_positions = 0;
  uint16_t num_pairs = 0;
  /// "primary\0monitor\0pair0\0pair1\0…": backend names and pair names, NUL separated.
  std::array<char, 16384> names{};
  uint32_t names_size = 0;
};

/// Reads and checks the header and checksum. `header` is filled when the result is kNone.
Reject DecodeHeader(const uint8_t* data, std::size_t size, Header* header);

/// Payload decoders: `payload` and `size` as found after the header. kNone or kBadPayload.
Reject DecodeJointState(const uint8_t* payload, std::size_t size, JointState* out);
Reject DecodeTimeRequest(const uint8_t* payload, std::size_t size, TimeRequest* out);
Reject DecodeDistanceReport(const uint8_t* payload, std::size_t size, DistanceReport* out);
Reject DecodeEnvironmentChunk(const uint8_t* payload, std::size_t size, EnvironmentChunk* out);
Reject DecodeEnvironmentAck(const uint8_t* payload, std::size_t size, EnvironmentAck* out);
Reject DecodeStatusReply(const uint8_t* payload, std::size_t size, StatusReply* out);
Reject DecodeSessionChallenge(const uint8_t* payload, std::size_t size, SessionChallenge* out);

/// Encoders write a whole datagram (header, payload, checksum, trailer with a zero MAC) into
/// `out` and return its size, or 0 when it does not fit in `capacity` or the message is out of
/// range.
std::size_t EncodeJointState(const Header& h, const JointState& m, uint8_t* out, std::size_t capacity);
std::size_t EncodeTimeRequest(const Header& h, const TimeRequest& m, uint8_t* out, std::size_t capacity);
std::size_t EncodeDistanceReport(const Header& h, const DistanceReport& m, uint8_t* out, std::size_t capacity);
/// `points_xyz` holds num_points × 3 floats.
std::size_t EncodeEnvironmentChunk(const Header& h, const EnvironmentChunk& m, const float* points_xyz, uint8_t* out,
                                   std::size_t capacity);
std::size_t EncodeEnvironmentAck(const Header& h, const EnvironmentAck& m, uint8_t* out, std::size_t capacity);
std::size_t EncodeStatusReply(const Header& h, const StatusReply& m, uint8_t* out, std::size_t capacity);
std::size_t EncodeSessionChallenge(const Header& h, const SessionChallenge& m, uint8_t* out, std::size_t capacity);

/// The CRC-32 (IEEE 802.3, as zlib computes it) of a datagram without its MAC (`size` bytes:
/// header, payload, key id and peer session) with its checksum field zeroed.
uint32_t DatagramChecksum(const uint8_t* data, std::size_t size);

}  // namespace craneguard::protocol
