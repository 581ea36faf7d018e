// The wire format: every message survives a round trip bit for bit, and every kind of damage a
// network or a hostile sender can do is rejected with its reason.

#include "craneguard/server/protocol.h"

#include "craneguard/server/message_auth.h"

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <zlib.h>

namespace craneguard::protocol {
namespace {

Header MakeHeader(MessageType type, uint64_t sequence = 7) {
  Header h;
  h.type = type;
  h.sequence = sequence;
  h.session = 0xabcdef01;
  return h;
}

std::vector<uint8_t> JointDatagram(int n = 6) {
  JointState m;
  m.send_time_ns = 123456789012345ull;
  m.sample_age = 0.004;
  m.num_positions = static_cast<uint16_t>(n);
  for (int i = 0; i < n; ++i) m.q[static_cast<std::size_t>(i)] = 0.1 * i - 0.25;
  std::vector<uint8_t> buf(kMaxDatagram);
  buf.resize(EncodeJointState(MakeHeader(MessageType::kJointState), m, buf.data(), buf.size()));
  return buf;
}

TEST(Protocol, HeaderLayoutIsLittleEndianAsDocumented) {
  const auto d = JointDatagram();
  ASSERT_EQ(d.size(), kHeaderSize + 24 + 6 * 8 + kTrailerSize);
  EXPECT_EQ(std::memcmp(d.data(), "CGRD", 4), 0);  // kMagic as a little-endian u32
  EXPECT_EQ(d[4], 4);  // version 4, LE
  EXPECT_EQ(d[5], 0);
  EXPECT_EQ(d[6], 1);  // type kJointState
  EXPECT_EQ(d[8], 24 + 48);  // payload size
  EXPECT_EQ(d[16], 7);       // sequence, LE
  EXPECT_EQ(d[24], 0x01);    // session, LE
  EXPECT_EQ(d[27], 0xab);
}

// docs/protocol.md's worked example, byte for byte: the encoder's bytes, the CRC and the MAC
// under the example key 00 01 02 … 1f (HMAC-SHA-512 truncated to 256 bits, libsodium's
// crypto_auth_hmacsha512256; the doc shows how to recompute it with Python's hmac module).
TEST(Protocol, TheDocumentedExampleIsWhatTheEncoderWrites) {
  JointState m;
  m.send_time_ns = 5;
  m.sample_age = 0.001;
  m.num_positions = 6;
  Header h;
  h.type = MessageType::kJointState;
  h.sequence = 1;
  h.session = 0x1234;
  h.key_id = 1;
  h.peer_session = 0xabcd;
  std::vector<uint8_t> d(kMaxDatagram);
  d.resize(EncodeJointState(h, m, d.data(), d.size()));
  std::array<uint8_t, kKeySize> key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(i);
  ASSERT_TRUE(auth::Seal(MakeClientKey(1, key.data(), key.size()), d.data(), d.size()));
  std::vector<uint8_t> expected = {0x43, 0x47, 0x52, 0x44, 0x04, 0x00, 0x01, 0x00, 0x48, 0x00, 0x00, 0x00, 0x8b, 0xb1, 0x0f, 0xe6,
                                   0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x34, 0x12, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
                                   0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xfc, 0xa9, 0xf1, 0xd2, 0x4d, 0x62, 0x50, 0x3f,
                                   0x06, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  expected.resize(104, 0x00);  // q = 0
  const std::vector<uint8_t> trailer = {0x01, 0x00, 0x00, 0x00, 0xcd, 0xab, 0x00, 0x00, 0xfe, 0xec, 0x8c, 0xcf, 0x97, 0x7c,
                                        0x2d, 0x0a, 0xa5, 0x50, 0xb9, 0xf4, 0x93, 0x7f, 0x12, 0x44, 0x49, 0x95, 0xc0, 0xf1,
                                        0x42, 0x7c, 0xd0, 0x5c, 0x42, 0x8b, 0x06, 0x4c, 0x1f, 0x73, 0x41, 0x2f};
  expected.insert(expected.end(), trailer.begin(), trailer.end());
  EXPECT_EQ(d, expected);
  // The CRC check value of the documented algorithm.
  const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc32(0L, check, 9), 0xCBF43926u);
}

// docs/protocol.md's second worked example: the server's distance report with one pair record
// and its certified clearance bound, MACed under the example key (bytes written from the
// document, independently of the encoder).
TEST(Protocol, TheDocumentedReportExampleIsWhatTheEncoderWrites) {
  auto m = std::make_unique<DistanceReport>();
  m->request_sequence = 1;
  m->request_send_time_ns = 5;
  m->environment_version = 1;
  m->joint_age = 0.001;
  m->environment_age = 0.0625;
  m->query_time = 0.0005;
  m->joint_sequence = 1;
  m->nearest_arrival = 4.25;
  m->separation = 2.8;
  m->num_pairs = 1;
  PairRecord& r = m->pairs[0];
  r.clearance_terms = 0x15;  // covering_a, env_spacing, env_noise
  r.distance = 0.25;
  r.p_WCa = {3.3, 0.0, 1.75};
  r.p_WCb = {3.3, 0.0, 1.5};
  r.nhat_BA_W = {0.0, 0.0, 1.0};
  r.clearance_lower_bound = 0.25 - 0.0833;
  r.data_age = 0.125;
  Header h;
  h.type = MessageType::kDistanceReport;
  h.sequence = 1;
  h.session = 0x5678;
  h.key_id = 1;
  h.peer_session = 0x1234;
  std::vector<uint8_t> d(kMaxDatagram);
  d.resize(EncodeDistanceReport(h, *m, d.data(), d.size()));
  std::array<uint8_t, kKeySize> key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(i);
  const ClientKey client = MakeClientKey(1, key.data(), key.size());
  ASSERT_TRUE(auth::Seal(client, d.data(), d.size()));
  const std::vector<uint8_t> expected = {
      0x43, 0x47, 0x52, 0x44, 0x04, 0x00, 0x03, 0x00, 0xb8, 0x00, 0x00, 0x00, 0x50, 0x0d, 0xac, 0xf0,
      0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x78, 0x56, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0xfc, 0xa9, 0xf1, 0xd2, 0x4d, 0x62, 0x50, 0x3f,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xb0, 0x3f, 0xfc, 0xa9, 0xf1, 0xd2, 0x4d, 0x62, 0x40, 0x3f,
      0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x11, 0x40, 0x66, 0x66, 0x66, 0x66, 0x66, 0x66, 0x06, 0x40,
      0x00, 0x00, 0x00, 0x00, 0x15, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xd0, 0x3f,
      0x66, 0x66, 0x66, 0x66, 0x66, 0x66, 0x0a, 0x40, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xfc, 0x3f, 0x66, 0x66, 0x66, 0x66, 0x66, 0x66, 0x0a, 0x40,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, 0x2e, 0x21, 0x1f, 0xf4, 0x6c, 0x56, 0xc5, 0x3f,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x3f,
      // trailer: key_id 1, peer_session 0x1234, MAC
      0x01, 0x00, 0x00, 0x00, 0x34, 0x12, 0x00, 0x00, 0x77, 0x60, 0x86, 0xe6, 0x42, 0x1a, 0x56, 0x93,
      0x2e, 0x80, 0x8b, 0x87, 0xec, 0x36, 0x0c, 0x38, 0xc3, 0x2d, 0x09, 0xe3, 0x22, 0x3c, 0x39, 0x1e,
      0x50, 0x2c, 0x58, 0x3c, 0xbb, 0xf9, 0xb4, 0x01};
  EXPECT_EQ(d, expected);
  EXPECT_TRUE(auth::Verify(client, expected.data(), expected.size()));
  Header back_header;
  ASSERT_EQ(DecodeHeader(expected.data(), expected.size(), &back_header), Reject::kNone);
  auto back = std::make_unique<DistanceReport>();
  ASSERT_EQ(DecodeDistanceReport(expected.data() + kHeaderSize, back_header.payload_size, back.get()), Reject::kNone);
  EXPECT_EQ(back->pairs[0].clearance_terms, 0x15u);
  EXPECT_EQ(back->pairs[0].clearance_lower_bound, 0.25 - 0.0833);
  EXPECT_EQ(back->pairs[0].data_age, 0.125);
  EXPECT_EQ(back->nearest_arrival, 4.25);
  EXPECT_EQ(back->separation, 2.8);
}

TEST(Protocol, JointStateRoundTrip) {
  const auto d = JointDatagram();
  Header h;
  ASSERT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kNone);
  EXPECT_EQ(h.type, MessageType::kJointState);
  EXPECT_EQ(h.sequence, 7u);
  EXPECT_EQ(h.session, 0xabcdef01u);
  JointState m;
  ASSERT_EQ(DecodeJointState(d.data() + kHeaderSize, h.payload_size, &m), Reject::kNone);
  EXPECT_EQ(m.send_time_ns, 123456789012345ull);
  EXPECT_EQ(m.sample_age, 0.004);
  ASSERT_EQ(m.num_positions, 6);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m.q[static_cast<std::size_t>(i)], 0.1 * i - 0.25);
}

TEST(Protocol, DistanceReportRoundTripKeepsEveryBit) {
  auto m = std::make_unique<DistanceReport>();
  m->request_sequence = 99;
  m->request_send_time_ns = 5;
  m->flags = kStaleJoints | kDisagreement;
  m->environment_version = 3;
  m->joint_age = 0.012;
  m->environment_age = 17.5;
  m->query_time = 4.2e-4;
  m->joint_sequence = 98;
  m->num_pairs = 26;
  for (int i = 0; i < 26; ++i) {
    PairRecord& r = m->pairs[static_cast<std::size_t>(i)];
    r.status = static_cast<uint8_t>(i % 5);
    r.flags = static_cast<uint8_t>(i % 2);
    r.distance = i == 3 ? std::numeric_limits<double>::infinity() : 0.01 * i + 1e-17;
    r.clearance_terms = static_cast<uint32_t>(i) * 0x01010101u;
    r.clearance_lower_bound = i == 5 ? std::nan("") : r.distance - 0.083;
    for (int k = 0; k < 3; ++k) {
      r.p_WCa[static_cast<std::size_t>(k)] = std::nextafter(1.0 * i, 2.0 * k);
      r.p_WCb[static_cast<std::size_t>(k)] = i == 4 ? std::nan("") : -0.3 * k;
      r.nhat_BA_W[static_cast<std::size_t>(k)] = k == 2 ? 1.0 : 0.0;
    }
  }
  std::vector<uint8_t> buf(kMaxDatagram);
  const std::size_t n = EncodeDistanceReport(MakeHeader(MessageType::kDistanceReport), *m, buf.data(), buf.size());
  ASSERT_EQ(n, kHeaderSize + kReportFixedSize + 26 * kPairRecordSize + kTrailerSize);
  Header h;
  ASSERT_EQ(DecodeHeader(buf.data(), n, &h), Reject::kNone);
  auto back = std::make_unique<DistanceReport>();
  ASSERT_EQ(DecodeDistanceReport(buf.data() + kHeaderSize, h.payload_size, back.get()), Reject::kNone);
  EXPECT_EQ(back->flags, m->flags);
  EXPECT_EQ(back->joint_sequence, 98u);
  EXPECT_EQ(back->query_time, m->query_time);
  ASSERT_EQ(back->num_pairs, 26);
  for (int i = 0; i < 26; ++i) {
    const auto& a = m->pairs[static_cast<std::size_t>(i)];
    const auto& b = back->pairs[static_cast<std::size_t>(i)];
    EXPECT_EQ(b.status, a.status);
    EXPECT_EQ(b.clearance_terms, a.clearance_terms);
    if (i == 5) EXPECT_TRUE(std::isnan(b.clearance_lower_bound));
    else EXPECT_EQ(b.clearance_lower_bound, a.clearance_lower_bound);
    EXPECT_EQ(b.flags, a.flags);
    EXPECT_EQ(std::memcmp(&a.distance, &b.distance, 8), 0);
    EXPECT_EQ(std::memcmp(a.p_WCa.data(), b.p_WCa.data(), 24), 0);
    EXPECT_EQ(std::memcmp(a.p_WCb.data(), b.p_WCb.data(), 24), 0);  // NaN payloads too
    EXPECT_EQ(std::memcmp(a.nhat_BA_W.data(), b.nhat_BA_W.data(), 24), 0);
  }
}

TEST(Protocol, EnvironmentChunkAckAndStatusRoundTrip) {
  std::vector<float> pts = {1.f, 2.f, 3.f, -4.5f, 0.f, 1e-3f};
  EnvironmentChunk c;
  c.update_id = 12;
  c.chunk_index = 1;
  c.chunk_count = 3;
  c.mode = ChunkMode::kReplace;
  c.origin_W = {5.6, 2.6, 2.4};
  c.num_points = 2;
  std::vector<uint8_t> buf(kMaxDatagram);
  std::size_t n = EncodeEnvironmentChunk(MakeHeader(MessageType::kEnvironmentChunk), c, pts.data(), buf.data(), buf.size());
  Header h;
  ASSERT_EQ(DecodeHeader(buf.data(), n, &h), Reject::kNone);
  EnvironmentChunk back;
  ASSERT_EQ(DecodeEnvironmentChunk(buf.data() + kHeaderSize, h.payload_size, &back), Reject::kNone);
  EXPECT_EQ(back.update_id, 12u);
  EXPECT_EQ(back.chunk_index, 1);
  EXPECT_EQ(back.chunk_count, 3);
  EXPECT_EQ(back.mode, ChunkMode::kReplace);
  EXPECT_EQ(back.origin_W[2], 2.4);
  float p[3];
  back.Point(1, p);
  EXPECT_EQ(p[0], -4.5f);
  EXPECT_EQ(p[2], 1e-3f);

  EnvironmentAck a{12, 2, 3, AckState::kBusy, 4};
  n = EncodeEnvironmentAck(MakeHeader(MessageType::kEnvironmentAck), a, buf.data(), buf.size());
  ASSERT_EQ(DecodeHeader(buf.data(), n, &h), Reject::kNone);
  EnvironmentAck ab;
  ASSERT_EQ(DecodeEnvironmentAck(buf.data() + kHeaderSize, h.payload_size, &ab), Reject::kNone);
  EXPECT_EQ(ab.state, AckState::kBusy);
  EXPECT_EQ(ab.environment_version, 4u);

  auto s = std::make_unique<StatusReply>();
  s->uptime = 12.5;
  s->counters[static_cast<std::size_t>(Counter::kRejected)] = 17;
  s->rejected[static_cast<std::size_t>(Reject::kBadChecksum)] = 9;
  const char names[] = "eobb\0brute\0grabber/environment";
  std::memcpy(s->names.data(), names, sizeof names);
  s->names_size = sizeof names;
  s->num_pairs = 1;
  n = EncodeStatusReply(MakeHeader(MessageType::kStatusReply), *s, buf.data(), buf.size());
  ASSERT_EQ(DecodeHeader(buf.data(), n, &h), Reject::kNone);
  auto sb = std::make_unique<StatusReply>();
  ASSERT_EQ(DecodeStatusReply(buf.data() + kHeaderSize, h.payload_size, sb.get()), Reject::kNone);
  EXPECT_EQ(sb->uptime, 12.5);
  EXPECT_EQ(sb->counters[static_cast<std::size_t>(Counter::kRejected)], 17u);
  EXPECT_EQ(sb->rejected[static_cast<std::size_t>(Reject::kBadChecksum)], 9u);
  EXPECT_EQ(sb->names_size, sizeof names);
  EXPECT_EQ(std::memcmp(sb->names.data(), names, sizeof names), 0);
}

TEST(Protocol, EveryTruncationIsRejected) {
  const auto d = JointDatagram();
  Header h;
  for (std::size_t n = 0; n < d.size(); ++n) {
    const Reject r = DecodeHeader(d.data(), n, &h);
    EXPECT_EQ(r, Reject::kTruncated) << n << " bytes";
  }
}

TEST(Protocol, TrailingBytesAndOversizedDatagramsAreRejected) {
  auto d = JointDatagram();
  d.push_back(0);
  Header h;
  EXPECT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kOversized);
  std::vector<uint8_t> big(kMaxDatagram + 1, 0);
  std::memcpy(big.data(), d.data(), kHeaderSize);
  EXPECT_EQ(DecodeHeader(big.data(), big.size(), &h), Reject::kOversized);
}

TEST(Protocol, EverySingleBitFlipIsDetected) {
  auto d = JointDatagram();
  std::array<uint8_t, kKeySize> bytes{};
  bytes.fill(0x5a);
  const ClientKey key = MakeClientKey(3, bytes.data(), bytes.size());
  ASSERT_TRUE(auth::Seal(key, d.data(), d.size()));
  Header h;
  ASSERT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kNone);
  ASSERT_TRUE(auth::Verify(key, d.data(), d.size()));
  // The CRC catches every flip but those in the MAC; the MAC catches every one.
  for (std::size_t byte = 0; byte < d.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto c = d;
      c[byte] = static_cast<uint8_t>(c[byte] ^ (1 << bit));
      if (byte < d.size() - kMacSize) EXPECT_NE(DecodeHeader(c.data(), c.size(), &h), Reject::kNone) << "byte " << byte << " bit " << bit;
      EXPECT_FALSE(auth::Verify(key, c.data(), c.size())) << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(Protocol, SessionChallengeRoundTrip) {
  Header h = MakeHeader(MessageType::kSessionChallenge, 3);
  h.key_id = 12;
  h.peer_session = 0x9999;
  SessionChallenge m{77, 1ull << 40};
  std::vector<uint8_t> buf(kMaxDatagram);
  const std::size_t n = EncodeSessionChallenge(h, m, buf.data(), buf.size());
  ASSERT_EQ(n, kHeaderSize + 16 + kTrailerSize);
  Header back;
  ASSERT_EQ(DecodeHeader(buf.data(), n, &back), Reject::kNone);
  EXPECT_EQ(back.type, MessageType::kSessionChallenge);
  EXPECT_EQ(back.key_id, 12u);
  EXPECT_EQ(back.peer_session, 0x9999u);
  SessionChallenge c;
  ASSERT_EQ(DecodeSessionChallenge(buf.data() + kHeaderSize, back.payload_size, &c), Reject::kNone);
  EXPECT_EQ(c.request_sequence, 77u);
  EXPECT_EQ(c.last_sequence, 1ull << 40);
  EXPECT_EQ(DecodeSessionChallenge(buf.data() + kHeaderSize, 15, &c), Reject::kBadPayload);
}

TEST(Protocol, WrongMagicVersionAndTypeAreNamed) {
  Header h;
  auto d = JointDatagram();
  d[0] ^= 0xff;
  EXPECT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kBadMagic);

  // A well-formed datagram of another version (its checksum is right): the version is the reason.
  // 1: no trailer; 2: the MAC trailer but 88-byte pair records without the clearance bound;
  // 3: 96-byte pair records without the data age.
  for (const uint8_t version : {1, 2, 3, 5}) {
    d = JointDatagram();
    d[4] = version;
    const uint32_t crc = DatagramChecksum(d.data(), d.size() - kMacSize);
    for (int i = 0; i < 4; ++i) d[12 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(crc >> (8 * i));
    EXPECT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kBadVersion) << int{version};
  }

  d = JointDatagram();
  d[6] = 42;
  const uint32_t crc2 = DatagramChecksum(d.data(), d.size() - kMacSize);
  for (int i = 0; i < 4; ++i) d[12 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(crc2 >> (8 * i));
  EXPECT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kUnknownType);

  d = JointDatagram();
  d[6] = 0;  // not a type at all
  d[7] = 0;
  const uint32_t crc3 = DatagramChecksum(d.data(), d.size() - kMacSize);
  for (int i = 0; i < 4; ++i) d[12 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(crc3 >> (8 * i));
  EXPECT_EQ(DecodeHeader(d.data(), d.size(), &h), Reject::kUnknownType);
}

TEST(Protocol, PayloadLayoutsAreCheckedAgainstTheirCounts) {
  JointState j;
  std::vector<uint8_t> p(24 + 8 * 6, 0);
  p[16] = 6;
  EXPECT_EQ(DecodeJointState(p.data(), p.size(), &j), Reject::kNone);
  p[16] = 7;  // says 7 positions, carries 6
  EXPECT_EQ(DecodeJointState(p.data(), p.size(), &j), Reject::kBadPayload);
  p[16] = 0xff;  // more than the protocol carries
  p[17] = 0xff;
  EXPECT_EQ(DecodeJointState(p.data(), p.size(), &j), Reject::kBadPayload);
  EXPECT_EQ(DecodeJointState(p.data(), 10, &j), Reject::kBadPayload);

  std::vector<uint8_t> c(48, 0);
  EnvironmentChunk chunk;
  c[6] = 1;  // one chunk, index 0, no points
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kNone);
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), 40, &chunk), Reject::kBadPayload);  // a version-3 chunk header
  c[9] = 1;  // free beams
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kNone);
  EXPECT_EQ(chunk.kind, ChunkKind::kFreeBeams);
  c[9] = 2;  // no such kind
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kBadPayload);
  c[9] = 0;
  for (const double age : {-0.001, std::nan(""), std::numeric_limits<double>::infinity(), 3600.5, 1e300}) {
    std::memcpy(c.data() + 40, &age, 8);  // a sample age that cannot be
    EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kBadPayload) << age;
  }
  const double age = 0.25;
  std::memcpy(c.data() + 40, &age, 8);
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kNone);
  EXPECT_EQ(chunk.sample_age, 0.25);
  c[4] = 1;  // index 1 of 1
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kBadPayload);
  c[4] = 0;
  c[8] = 7;  // no such mode
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kBadPayload);
  c[8] = 0;
  const double nan = std::nan("");
  std::memcpy(c.data() + 16, &nan, 8);  // a NaN scanner origin
  EXPECT_EQ(DecodeEnvironmentChunk(c.data(), c.size(), &chunk), Reject::kBadPayload);

  auto report = std::make_unique<DistanceReport>();
  std::vector<uint8_t> r(kReportFixedSize + kPairRecordSize, 0);
  r[56] = 2;  // says 2 pairs, carries 1
  EXPECT_EQ(DecodeDistanceReport(r.data(), r.size(), report.get()), Reject::kBadPayload);
}

TEST(Protocol, RandomBytesNeverDecodeAsValid) {
  std::mt19937_64 rng(3);
  std::vector<uint8_t> buf(4096);
  Header h;
  int accepted = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const std::size_t n = rng() % buf.size();
    for (std::size_t i = 0; i < n; ++i) buf[i] = static_cast<uint8_t>(rng());
    if (trial % 2) {  // half of them with a valid magic and version, to reach the later checks
      std::memcpy(buf.data(), "CGRD", 4);
      buf[4] = 1;
      buf[5] = 0;
    }
    accepted += DecodeHeader(buf.data(), n, &h) == Reject::kNone;
  }
  EXPECT_EQ(accepted, 0);
}

TEST(Protocol, FlagsPrintByName) {
  char s[128];
  FlagsToString(0, s, sizeof s);
  EXPECT_STREQ(s, "ok");
  FlagsToString(kStaleJoints | kDeadlineMissed | kLostServer, s, sizeof s);
  EXPECT_STREQ(s, "stale_joints,deadline_missed,lost_server");
  FlagsToString(kStaleJoints | kDeadlineMissed, s, 8);  // never overruns
  EXPECT_LT(std::strlen(s), 8u);
}

}  // namespace
}  // namespace craneguard::protocol
