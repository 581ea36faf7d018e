// libFuzzer target for the collision server's message parser (src/server/protocol.cc).
//
// The first input byte picks how the rest is fed:
//   even: as a raw datagram (header, checksum and all), the way the server receives it;
//   odd:  as a payload wrapped in a valid header, trailer and checksum of the type in the second
//         byte, so the fuzzer reaches the payload decoders instead of stopping at the CRC.
// (The MAC is not checked here: it is libsodium's, and message_auth checks it before any decoder.)
// Whatever decodes must re-encode to the same bytes and decode to the same values; anything else
// (a crash, a sanitizer report, a mismatch) is a finding.

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "craneguard/server/protocol.h"

using namespace craneguard::protocol;

namespace {

[[noreturn]] void Finding(const char* what) {
  __builtin_printf("protocol_fuzzer: %s\n", what);
  std::abort();
}

// Decodes the datagram's payload as its type says, re-encodes it and compares the bytes.
void CheckDatagram(const uint8_t* data, std::size_t size) {
  Header h;
  if (DecodeHeader(data, size, &h) != Reject::kNone) return;
  const uint8_t* payload = data + kHeaderSize;
  static std::vector<uint8_t> again(kMaxDatagram);
  std::size_t n = 0;
  switch (h.type) {
    case MessageType::kJointState: {
      JointState m;
      if (DecodeJointState(payload, h.payload_size, &m) != Reject::kNone) return;
      n = EncodeJointState(h, m, again.data(), again.size());
      break;
    }
    case MessageType::kReportRequest:
    case MessageType::kStatusRequest: {
      TimeRequest m;
      if (DecodeTimeRequest(payload, h.payload_size, &m) != Reject::kNone) return;
      n = EncodeTimeRequest(h, m, again.data(), again.size());
      break;
    }
    case MessageType::kDistanceReport: {
      static auto m = std::make_unique<DistanceReport>();
      if (DecodeDistanceReport(payload, h.payload_size, m.get()) != Reject::kNone) return;
      n = EncodeDistanceReport(h, *m, again.data(), again.size());
      // Reserved bytes are written as zero: compare the decoded values instead of the bytes.
      static auto back = std::make_unique<DistanceReport>();
      Header h2;
      if (n == 0 || DecodeHeader(again.data(), n, &h2) != Reject::kNone ||
          DecodeDistanceReport(again.data() + kHeaderSize, h2.payload_size, back.get()) != Reject::kNone)
        Finding("a decoded report does not re-encode");
      if (back->num_pairs != m->num_pairs || back->flags != m->flags || back->joint_sequence != m->joint_sequence)
        Finding("a report changed in the round trip");
      for (int i = 0; i < m->num_pairs; ++i) {
        const PairRecord& a = m->pairs[static_cast<std::size_t>(i)];
        const PairRecord& b = back->pairs[static_cast<std::size_t>(i)];
        // Bit patterns, so NaN payloads count too (the struct has padding: no memcmp of it).
        if (a.status != b.status || a.flags != b.flags || std::memcmp(&a.distance, &b.distance, 8) != 0 ||
            std::memcmp(a.p_WCa.data(), b.p_WCa.data(), 24) != 0 || std::memcmp(a.p_WCb.data(), b.p_WCb.data(), 24) != 0 ||
            std::memcmp(a.nhat_BA_W.data(), b.nhat_BA_W.data(), 24) != 0)
          Finding("a pair record changed in the round trip");
      }
      return;
    }
    case MessageType::kEnvironmentChunk: {
      EnvironmentChunk m;
      if (DecodeEnvironmentChunk(payload, h.payload_size, &m) != Reject::kNone) return;
      std::vector<float> points(3 * m.num_points);
      for (uint32_t i = 0; i < m.num_points; ++i) m.Point(i, &points[3 * i]);
      n = EncodeEnvironmentChunk(h, m, points.data(), again.data(), again.size());
      // Reserved bytes are zeroed on encoding, so compare decoded fields.
      EnvironmentChunk back;
      Header h2;
      if (n == 0 || DecodeHeader(again.data(), n, &h2) != Reject::kNone ||
          DecodeEnvironmentChunk(again.data() + kHeaderSize, h2.payload_size, &back) != Reject::kNone)
        Finding("a decoded chunk does not re-encode");
      if (back.num_points != m.num_points || back.chunk_index != m.chunk_index ||
          std::memcmp(back.points, m.points, 12u * m.num_points) != 0)
        Finding("a chunk changed in the round trip");
      return;
    }
    case MessageType::kEnvironmentAck: {
      EnvironmentAck m;
      if (DecodeEnvironmentAck(payload, h.payload_size, &m) != Reject::kNone) return;
      n = EncodeEnvironmentAck(h, m, again.data(), again.size());
      EnvironmentAck back;
      Header h2;
      if (n == 0 || DecodeHeader(again.data(), n, &h2) != Reject::kNone ||
          DecodeEnvironmentAck(again.data() + kHeaderSize, h2.payload_size, &back) != Reject::kNone ||
          back.update_id != m.update_id || back.state != m.state)
        Finding("an ack changed in the round trip");
      return;
    }
    case MessageType::kSessionChallenge: {
      SessionChallenge m;
      if (DecodeSessionChallenge(payload, h.payload_size, &m) != Reject::kNone) return;
      n = EncodeSessionChallenge(h, m, again.data(), again.size());
      break;
    }
    case MessageType::kStatusReply: {
      static auto m = std::make_unique<StatusReply>();
      if (DecodeStatusReply(payload, h.payload_size, m.get()) != Reject::kNone) return;
      n = EncodeStatusReply(h, *m, again.data(), again.size());
      static auto back = std::make_unique<StatusReply>();
      Header h2;
      if (n == 0 || DecodeHeader(again.data(), n, &h2) != Reject::kNone ||
          DecodeStatusReply(again.data() + kHeaderSize, h2.payload_size, back.get()) != Reject::kNone ||
          back->names_size != m->names_size || std::memcmp(back->names.data(), m->names.data(), m->names_size) != 0)
        Finding("a status changed in the round trip");
      return;
    }
  }
  // Joint states, time requests and challenges have no reserved bytes that carry data except the
  // joint state's padding: compare everything but it and the MAC (the encoder leaves it zero).
  if (n != size) Finding("a re-encoded datagram has another size");
  const std::size_t end = size - kMacSize;
  if (h.type == MessageType::kJointState) {
    if (std::memcmp(again.data() + kHeaderSize, data + kHeaderSize, 16) != 0 ||
        std::memcmp(again.data() + kHeaderSize + 24, data + kHeaderSize + 24, end - kHeaderSize - 24) != 0)
      Finding("a joint state changed in the round trip");
  } else if (std::memcmp(again.data() + kHeaderSize, data + kHeaderSize, end - kHeaderSize) != 0) {
    Finding("a request changed in the round trip");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  if ((data[0] & 1) == 0) {
    CheckDatagram(data + 1, size - 1);
    return 0;
  }
  // Wrap the payload in a valid header, a trailer (key id 1, peer session 2, zero MAC) and checksum.
  const std::size_t payload = size - 2;
  if (kHeaderSize + payload + kTrailerSize > kMaxDatagram) return 0;
  static std::vector<uint8_t> d(kMaxDatagram);
  std::memset(d.data(), 0, kHeaderSize);
  const uint32_t magic = kMagic;
  for (int i = 0; i < 4; ++i) d[static_cast<std::size_t>(i)] = static_cast<uint8_t>(magic >> (8 * i));
  d[4] = static_cast<uint8_t>(kVersion);
  d[6] = static_cast<uint8_t>(1 + data[1] % 8);
  for (int i = 0; i < 4; ++i) d[8 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(payload >> (8 * i));
  std::memcpy(d.data() + kHeaderSize, data + 2, payload);
  const std::size_t total = kHeaderSize + payload + kTrailerSize;
  std::memset(d.data() + kHeaderSize + payload, 0, kTrailerSize);
  d[kHeaderSize + payload] = 1;
  d[kHeaderSize + payload + 4] = 2;
  const uint32_t crc = DatagramChecksum(d.data(), total - kMacSize);
  for (int i = 0; i < 4; ++i) d[12 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(crc >> (8 * i));
  Header h;
  if (DecodeHeader(d.data(), total, &h) != Reject::kNone) Finding("a valid header was rejected");
  if (h.key_id != 1 || h.peer_session != 2) Finding("the trailer's ids were misread");
  CheckDatagram(d.data(), total);
  return 0;
}
