#include "craneguard/server/protocol.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <zlib.h>

namespace craneguard::protocol {
namespace {

// Little-endian field access by shifts, so the layout does not depend on the host.
template <typename U>
void PutUint(uint8_t* p, U v) {
  for (std::size_t i = 0; i < sizeof(U); ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
template <typename U>
U GetUint(const uint8_t* p) {
  U v = 0;
  for (std::size_t i = 0; i < sizeof(U); ++i) v = static_cast<U>(v | (static_cast<U>(p[i]) << (8 * i)));
  return v;
}
void PutF64(uint8_t* p, double v) { PutUint<uint64_t>(p, std::bit_cast<uint64_t>(v)); }
double GetF64(const uint8_t* p) { return std::bit_cast<double>(GetUint<uint64_t>(p)); }
void PutF32(uint8_t* p, float v) { PutUint<uint32_t>(p, std::bit_cast<uint32_t>(v)); }
float GetF32(const uint8_t* p) { return std::bit_cast<float>(GetUint<uint32_t>(p)); }

constexpr std::size_t kJointFixed = 24;
constexpr std::size_t kChunkFixed = 48;
constexpr std::size_t kAckSize = 16;
constexpr std::size_t kStatusFixed = 80;

constexpr std::size_t kChallengeSize = 16;

// Writes the header for a payload of `payload_size` bytes already in place after it, the
// trailer with the ids and a zero MAC (sealed later), and the checksum over all but the MAC.
// The caller has checked that kHeaderSize + payload_size + kTrailerSize fits.
std::size_t Finish(const Header& h, MessageType type, std::size_t payload_size, uint8_t* out) {
  PutUint<uint32_t>(out + 0, kMagic);
  PutUint<uint16_t>(out + 4, h.version);
  PutUint<uint16_t>(out + 6, static_cast<uint16_t>(type));
  PutUint<uint32_t>(out + 8, static_cast<uint32_t>(payload_size));
  PutUint<uint32_t>(out + 12, 0);
  PutUint<uint64_t>(out + 16, h.sequence);
  PutUint<uint32_t>(out + 24, h.session);
  PutUint<uint32_t>(out + 28, h.flags);
  uint8_t* t = out + kHeaderSize + payload_size;
  PutUint<uint32_t>(t, h.key_id);
  PutUint<uint32_t>(t + 4, h.peer_session);
  std::memset(t + 8, 0, kMacSize);
  const std::size_t size = kHeaderSize + payload_size + kTrailerSize;
  PutUint<uint32_t>(out + 12, DatagramChecksum(out, size - kMacSize));
  return size;
}

// Room for a payload of `payload` bytes with header and trailer.
bool Fits(std::size_t payload, std::size_t capacity) { return kHeaderSize + payload + kTrailerSize <= capacity; }

}  // namespace

void FlagsToString(uint32_t flags, char* out, std::size_t size) {
  if (size == 0) return;
  static constexpr struct {
    uint32_t bit;
    const char* name;
  } kNames[] = {{kStaleJoints, "stale_joints"},   {kStaleEnvironment, "stale_environment"},
                {kDeadlineMissed, "deadline_missed"}, {kDisagreement, "disagreement"},
                {kBackendError, "backend_error"}, {kInvalidJoints, "invalid_joints"},
                {kNoJoints, "no_joints"},         {kBudgetExhausted, "budget_exhausted"},
                {kClearanceLow, "clearance_low"}, {kProtectiveStop, "protective_stop"},
                {kLostServer, "lost_server"}};
  std::size_t used = 0;
  out[0] = '\0';
  if (flags == 0) {
    std::snprintf(out, size, "ok");
    return;
  }
  for (const auto& n : kNames) {
    if (!(flags & n.bit) || used >= size) continue;
    const int w = std::snprintf(out + used, size - used, "%s%s", used ? "," : "", n.name);
    if (w > 0) used += static_cast<std::size_t>(w);
  }
}

const char* ToString(Reject reason) {
  switch (reason) {
    case Reject::kNone: return "none";
    case Reject::kTruncated: return "truncated";
    case Reject::kOversized: return "oversized";
    case Reject::kBadMagic: return "bad_magic";
    case Reject::kBadVersion: return "bad_version";
    case Reject::kBadChecksum: return "bad_checksum";
    case Reject::kUnknownType: return "unknown_type";
    case Reject::kBadPayload: return "bad_payload";
    case Reject::kReplayed: return "replayed";
    case Reject::kUnknownKey: return "unknown_key";
    case Reject::kBadMac: return "bad_mac";
    case Reject::kWrongRole: return "wrong_role";
    case Reject::kStaleSession: return "stale_session";
    case Reject::kCount: break;
  }
  return "?";
}

uint32_t DatagramChecksum(const uint8_t* data, std::size_t size) {
  static constexpr uint8_t kZero[4] = {0, 0, 0, 0};
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, data, 12);
  crc = crc32(crc, kZero, 4);
  if (size > 16) crc = crc32(crc, data + 16, static_cast<uInt>(size - 16));
  return static_cast<uint32_t>(crc);
}

Reject DecodeHeader(const uint8_t* data, std::size_t size, Header* header) {
  if (size < kHeaderSize + kTrailerSize) return Reject::kTruncated;
  if (size > kMaxDatagram) return Reject::kOversized;
  if (GetUint<uint32_t>(data) != kMagic) return Reject::kBadMagic;
  const uint16_t version = GetUint<uint16_t>(data + 4);
  if (version != kVersion) return Reject::kBadVersion;
  const uint32_t payload = GetUint<uint32_t>(data + 8);
  const std::size_t room = size - kHeaderSize - kTrailerSize;
  if (payload > room) return Reject::kTruncated;
  if (payload < room) return Reject::kOversized;
  if (GetUint<uint32_t>(data + 12) != DatagramChecksum(data, size - kMacSize)) return Reject::kBadChecksum;
  const uint16_t type = GetUint<uint16_t>(data + 6);
  if (type < 1 || type > 8) return Reject::kUnknownType;
  header->version = version;
  header->type = static_cast<MessageType>(type);
  header->payload_size = payload;
  header->sequence = GetUint<uint64_t>(data + 16);
  header->session = GetUint<uint32_t>(data + 24);
  header->flags = GetUint<uint32_t>(data + 28);
  header->key_id = GetUint<uint32_t>(data + kHeaderSize + payload);
  header->peer_session = GetUint<uint32_t>(data + kHeaderSize + payload + 4);
  return Reject::kNone;
}

Reject DecodeJointState(const uint8_t* p, std::size_t size, JointState* out) {
  if (size < kJointFixed) return Reject::kBadPayload;
  const uint16_t n = GetUint<uint16_t>(p + 16);
  if (n > kMaxPositions || size != kJointFixed + 8u * n) return Reject::kBadPayload;
  out->send_time_ns = GetUint<uint64_t>(p);
  out->sample_age = GetF64(p + 8);
  out->num_positions = n;
  for (uint16_t i = 0; i < n; ++i) out->q[i] = GetF64(p + kJointFixed + 8u * i);
  return Reject::kNone;
}

std::size_t EncodeJointState(const Header& h, const JointState& m, uint8_t* out, std::size_t capacity) {
  const std::size_t payload = kJointFixed + 8u * m.num_positions;
  if (m.num_positions > kMaxPositions || !Fits(payload, capacity)) return 0;
  uint8_t* p = out + kHeaderSize;
  PutUint<uint64_t>(p, m.send_time_ns);
  PutF64(p + 8, m.sample_age);
  PutUint<uint16_t>(p + 16, m.num_positions);
  PutUint<uint16_t>(p + 18, 0);
  PutUint<uint32_t>(p + 20, 0);
  for (uint16_t i = 0; i < m.num_positions; ++i) PutF64(p + kJointFixed + 8u * i, m.q[i]);
  return Finish(h, MessageType::kJointState, payload, out);
}

Reject DecodeTimeRequest(const uint8_t* p, std::size_t size, TimeRequest* out) {
  if (size != 8) return Reject::kBadPayload;
  out->send_time_ns = GetUint<uint64_t>(p);
  return Reject::kNone;
}

std::size_t EncodeTimeRequest(const Header& h, const TimeRequest& m, uint8_t* out, std::size_t capacity) {
  if (!Fits(8, capacity)) return 0;
  if (h.type != MessageType::kReportRequest && h.type != MessageType::kStatusRequest) return 0;
  PutUint<uint64_t>(out + kHeaderSize, m.send_time_ns);
  return Finish(h, h.type, 8, out);
}

Reject DecodeDistanceReport(const uint8_t* p, std::size_t size, DistanceReport* out) {
  if (size < kReportFixedSize) return Reject::kBadPayload;
  const uint16_t n = GetUint<uint16_t>(p + 56);
  if (n > kMaxPairs || size != kReportFixedSize + kPairRecordSize * n) return Reject::kBadPayload;
  out->request_sequence = GetUint<uint64_t>(p);
  out->request_send_time_ns = GetUint<uint64_t>(p + 8);
  out->flags = GetUint<uint32_t>(p + 16);
  out->environment_version = GetUint<uint32_t>(p + 20);
  out->joint_age = GetF64(p + 24);
  out->environment_age = GetF64(p + 32);
  out->query_time = GetF64(p + 40);
  out->joint_sequence = GetUint<uint64_t>(p + 48);
  out->nearest_arrival = GetF64(p + 64);
  out->separation = GetF64(p + 72);
  out->num_pairs = n;
  for (uint16_t i = 0; i < n; ++i) {
    const uint8_t* r = p + kReportFixedSize + kPairRecordSize * i;
    PairRecord& pr = out->pairs[i];
    pr.status = r[0];
    pr.flags = r[1];
    pr.clearance_terms = GetUint<uint32_t>(r + 4);
    pr.distance = GetF64(r + 8);
    pr.clearance_lower_bound = GetF64(r + 88);
    pr.data_age = GetF64(r + 96);
    for (int k = 0; k < 3; ++k) {
      pr.p_WCa[k] = GetF64(r + 16 + 8 * k);
      pr.p_WCb[k] = GetF64(r + 40 + 8 * k);
      pr.nhat_BA_W[k] = GetF64(r + 64 + 8 * k);
    }
  }
  return Reject::kNone;
}

std::size_t EncodeDistanceReport(const Header& h, const DistanceReport& m, uint8_t* out, std::size_t capacity) {
  const std::size_t payload = kReportFixedSize + kPairRecordSize * m.num_pairs;
  if (m.num_pairs > kMaxPairs || !Fits(payload, capacity)) return 0;
  uint8_t* p = out + kHeaderSize;
  std::memset(p, 0, payload);
  PutUint<uint64_t>(p, m.request_sequence);
  PutUint<uint64_t>(p + 8, m.request_send_time_ns);
  PutUint<uint32_t>(p + 16, m.flags);
  PutUint<uint32_t>(p + 20, m.environment_version);
  PutF64(p + 24, m.joint_age);
  PutF64(p + 32, m.environment_age);
  PutF64(p + 40, m.query_time);
  PutUint<uint64_t>(p + 48, m.joint_sequence);
  PutUint<uint16_t>(p + 56, m.num_pairs);
  PutF64(p + 64, m.nearest_arrival);
  PutF64(p + 72, m.separation);
  for (uint16_t i = 0; i < m.num_pairs; ++i) {
    uint8_t* r = p + kReportFixedSize + kPairRecordSize * i;
    const PairRecord& pr = m.pairs[i];
    r[0] = pr.status;
    r[1] = pr.flags;
    PutUint<uint32_t>(r + 4, pr.clearance_terms);
    PutF64(r + 8, pr.distance);
    PutF64(r + 88, pr.clearance_lower_bound);
    PutF64(r + 96, pr.data_age);
    for (int k = 0; k < 3; ++k) {
      PutF64(r + 16 + 8 * k, pr.p_WCa[k]);
      PutF64(r + 40 + 8 * k, pr.p_WCb[k]);
      PutF64(r + 64 + 8 * k, pr.nhat_BA_W[k]);
    }
  }
  return Finish(h, MessageType::kDistanceReport, payload, out);
}

void EnvironmentChunk::Point(uint32_t i, float* xyz) const {
  for (int k = 0; k < 3; ++k) xyz[k] = GetF32(points + 12u * i + 4u * static_cast<unsigned>(k));
}

Reject DecodeEnvironmentChunk(const uint8_t* p, std::size_t size, EnvironmentChunk* out) {
  if (size < kChunkFixed) return Reject::kBadPayload;
  const uint32_t n = GetUint<uint32_t>(p + 12);
  if (n > kMaxChunkPoints || size != kChunkFixed + 12u * n) return Reject::kBadPayload;
  const uint16_t index = GetUint<uint16_t>(p + 4), count = GetUint<uint16_t>(p + 6);
  if (count == 0 || index >= count || p[8] > 1 || p[9] > 1) return Reject::kBadPayload;
  out->update_id = GetUint<uint32_t>(p);
  out->chunk_index = index;
  out->chunk_count = count;
  out->mode = static_cast<ChunkMode>(p[8]);
  out->kind = static_cast<ChunkKind>(p[9]);
  out->sample_age = GetF64(p + 40);
  if (!(out->sample_age >= 0 && out->sample_age <= kMaxSampleAge)) return Reject::kBadPayload;
  out->num_points = n;
  for (int k = 0; k < 3; ++k) {
    out->origin_W[k] = GetF64(p + 16 + 8 * k);
    if (!std::isfinite(out->origin_W[k])) return Reject::kBadPayload;
  }
  out->points = p + kChunkFixed;
  return Reject::kNone;
}

std::size_t EncodeEnvironmentChunk(const Header& h, const EnvironmentChunk& m, const float* points_xyz, uint8_t* out,
                                   std::size_t capacity) {
  const std::size_t payload = kChunkFixed + 12u * m.num_points;
  if (m.num_points > kMaxChunkPoints || !Fits(payload, capacity)) return 0;
  uint8_t* p = out + kHeaderSize;
  std::memset(p, 0, kChunkFixed);
  PutUint<uint32_t>(p, m.update_id);
  PutUint<uint16_t>(p + 4, m.chunk_index);
  PutUint<uint16_t>(p + 6, m.chunk_count);
  p[8] = static_cast<uint8_t>(m.mode);
  p[9] = static_cast<uint8_t>(m.kind);
  PutUint<uint32_t>(p + 12, m.num_points);
  for (int k = 0; k < 3; ++k) PutF64(p + 16 + 8 * k, m.origin_W[k]);
  PutF64(p + 40, m.sample_age);
  for (uint32_t i = 0; i < 3 * m.num_points; ++i) PutF32(p + kChunkFixed + 4u * i, points_xyz[i]);
  return Finish(h, MessageType::kEnvironmentChunk, payload, out);
}

Reject DecodeEnvironmentAck(const uint8_t* p, std::size_t size, EnvironmentAck* out) {
  if (size != kAckSize || p[8] > 3) return Reject::kBadPayload;
  out->update_id = GetUint<uint32_t>(p);
  out->chunks_received = GetUint<uint16_t>(p + 4);
  out->chunk_count = GetUint<uint16_t>(p + 6);
  out->state = static_cast<AckState>(p[8]);
  out->environment_version = GetUint<uint32_t>(p + 12);
  return Reject::kNone;
}

std::size_t EncodeEnvironmentAck(const Header& h, const EnvironmentAck& m, uint8_t* out, std::size_t capacity) {
  if (!Fits(kAckSize, capacity)) return 0;
  uint8_t* p = out + kHeaderSize;
  std::memset(p, 0, kAckSize);
  PutUint<uint32_t>(p, m.update_id);
  PutUint<uint16_t>(p + 4, m.chunks_received);
  PutUint<uint16_t>(p + 6, m.chunk_count);
  p[8] = static_cast<uint8_t>(m.state);
  PutUint<uint32_t>(p + 12, m.environment_version);
  return Finish(h, MessageType::kEnvironmentAck, kAckSize, out);
}

Reject DecodeStatusReply(const uint8_t* p, std::size_t size, StatusReply* out) {
  if (size < kStatusFixed) return Reject::kBadPayload;
  const uint16_t nc = GetUint<uint16_t>(p + 64), nr = GetUint<uint16_t>(p + 66);
  const uint32_t names = GetUint<uint32_t>(p + 72);
  if (names > out->names.size() || size != kStatusFixed + 8u * (nc + nr) + names) return Reject::kBadPayload;
  out->request_sequence = GetUint<uint64_t>(p);
  out->request_send_time_ns = GetUint<uint64_t>(p + 8);
  out->uptime = GetF64(p + 16);
  out->flags = GetUint<uint32_t>(p + 24);
  out->environment_version = GetUint<uint32_t>(p + 28);
  out->joint_age = GetF64(p + 32);
  out->environment_age = GetF64(p + 40);
  out->last_query_time = GetF64(p + 48);
  out->max_query_time = GetF64(p + 56);
  out->num_positions = GetUint<uint16_t>(p + 68);
  out->num_pairs = GetUint<uint16_t>(p + 70);
  // Newer servers may send more counters: read those this side knows.
  out->counters.fill(0);
  out->rejected.fill(0);
  const uint8_t* c = p + kStatusFixed;
  for (uint16_t i = 0; i < nc; ++i)
    if (i < out->counters.size()) out->counters[i] = GetUint<uint64_t>(c + 8u * i);
  c += 8u * nc;
  for (uint16_t i = 0; i < nr; ++i)
    if (i < out->rejected.size()) out->rejected[i] = GetUint<uint64_t>(c + 8u * i);
  c += 8u * nr;
  std::memcpy(out->names.data(), c, names);
  out->names_size = names;
  return Reject::kNone;
}

std::size_t EncodeStatusReply(const Header& h, const StatusReply& m, uint8_t* out, std::size_t capacity) {
  const std::size_t nc = m.counters.size(), nr = m.rejected.size();
  const std::size_t payload = kStatusFixed + 8u * (nc + nr) + m.names_size;
  if (m.names_size > m.names.size() || !Fits(payload, capacity)) return 0;
  uint8_t* p = out + kHeaderSize;
  std::memset(p, 0, kStatusFixed);
  PutUint<uint64_t>(p, m.request_sequence);
  PutUint<uint64_t>(p + 8, m.request_send_time_ns);
  PutF64(p + 16, m.uptime);
  PutUint<uint32_t>(p + 24, m.flags);
  PutUint<uint32_t>(p + 28, m.environment_version);
  PutF64(p + 32, m.joint_age);
  PutF64(p + 40, m.environment_age);
  PutF64(p + 48, m.last_query_time);
  PutF64(p + 56, m.max_query_time);
  PutUint<uint16_t>(p + 64, static_cast<uint16_t>(nc));
  PutUint<uint16_t>(p + 66, static_cast<uint16_t>(nr));
  PutUint<uint16_t>(p + 68, m.num_positions);
  PutUint<uint16_t>(p + 70, m.num_pairs);
  PutUint<uint32_t>(p + 72, m.names_size);
  uint8_t* c = p + kStatusFixed;
  for (std::size_t i = 0; i < nc; ++i) PutUint<uint64_t>(c + 8 * i, m.counters[i]);
  c += 8 * nc;
  for (std::size_t i = 0; i < nr; ++i) PutUint<uint64_t>(c + 8 * i, m.rejected[i]);
  c += 8 * nr;
  std::memcpy(c, m.names.data(), m.names_size);
  return Finish(h, MessageType::kStatusReply, payload, out);
}

Reject DecodeSessionChallenge(const uint8_t* p, std::size_t size, SessionChallenge* out) {
  if (size != kChallengeSize) return Reject::kBadPayload;
  out->request_sequence = GetUint<uint64_t>(p);
  out->last_sequence = GetUint<uint64_t>(p + 8);
  return Reject::kNone;
}

std::size_t EncodeSessionChallenge(const Header& h, const SessionChallenge& m, uint8_t* out, std::size_t capacity) {
  if (!Fits(kChallengeSize, capacity)) return 0;
  PutUint<uint64_t>(out + kHeaderSize, m.request_sequence);
  PutUint<uint64_t>(out + kHeaderSize + 8, m.last_sequence);
  return Finish(h, MessageType::kSessionChallenge, kChallengeSize, out);
}

}  // namespace craneguard::protocol
