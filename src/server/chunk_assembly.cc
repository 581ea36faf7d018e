// CollisionService: environment updates arriving as chunks. Collects one client's chunks of an
// update into the receiving buffer and hands a complete update to the builder thread. Service
// thread: no allocation (the buffers are reserved at construction), no lock, no throw.

#include "collision_service_internal.h"

#include <algorithm>
#include <cmath>

namespace craneguard {

using protocol::Counter;
using protocol::MessageType;
using protocol::Reject;
using internal::kBadPayload;

std::size_t CollisionService::HandleChunk(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                                          std::size_t capacity) noexcept {
  protocol::EnvironmentChunk c;
  if (protocol::DecodeEnvironmentChunk(payload, h.payload_size, &c) != Reject::kNone) return kBadPayload;
  for (uint32_t i = 0; i < c.num_points; ++i) {
    float p[3];
    c.Point(i, p);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return kBadPayload;
  }
  ++counters_[static_cast<std::size_t>(Counter::kEnvironmentChunks)];
  UpdateBuffer& u = receiving_;
  protocol::EnvironmentAck ack;
  ack.update_id = c.update_id;
  ack.chunk_count = c.chunk_count;
  auto reply_ack = [&](protocol::AckState state) {
    ack.state = state;
    ack.chunks_received = u.active && u.update_id == c.update_id && u.sender == h.key_id ? u.chunks_received : 0;
    ack.environment_version = current_->version;
    return protocol::EncodeEnvironmentAck(ReplyHeader(h), ack, reply, capacity);
  };
  // An update is one client's: ids are chosen by each client, so the same id under another
  // key is another update.
  if (!u.active || u.update_id != c.update_id || u.sender != h.key_id) {
    if (u.active && ShouldLogKind(kLogAbandoned))
      Log("environment update %u abandoned with %u of %u chunks: update %u started", u.update_id, u.chunks_received, u.chunk_count,
          c.update_id);
    u.active = true;
    u.sender = h.key_id;
    u.update_id = c.update_id;
    u.mode = c.mode;
    u.chunk_count = c.chunk_count;
    u.chunks_received = 0;
    std::fill(u.received.begin(), u.received.begin() + c.chunk_count, 0);
    u.points.clear();
    u.line.clear();
    u.origins_W.clear();
    u.line_kind.clear();
    u.captured_at = std::numeric_limits<double>::infinity();
  }
  if (live_ && c.mode == protocol::ChunkMode::kReplace) {
    // A live map forgets by seeing through, never by being replaced wholesale.
    if (ShouldLogKind(kLogChunkMismatch)) Log("environment update %u rejected: this server keeps a live map, scans are merged into it, not replaced",
        c.update_id);
    u.active = false;
    return reply_ack(protocol::AckState::kRejected);
  }
  if (c.chunk_count != u.chunk_count || c.mode != u.mode) {
    if (ShouldLogKind(kLogChunkMismatch)) Log("environment update %u: chunk %u says %u chunks (mode %u), the update has %u (mode %u): rejected", c.update_id, c.chunk_index,
        c.chunk_count, static_cast<unsigned>(c.mode), u.chunk_count, static_cast<unsigned>(u.mode));
    return reply_ack(protocol::AckState::kRejected);
  }
  if (!u.received[c.chunk_index]) {
    if (u.points.size() / 3 + c.num_points > config_.max_update_points) {
      if (ShouldLogKind(kLogTooLarge)) Log("environment update %u rejected: more than %zu points (server.max_update_points)", c.update_id, config_.max_update_points);
      const std::size_t n = reply_ack(protocol::AckState::kRejected);
      u.active = false;
      return n;
    }
    const int32_t line = static_cast<int32_t>(u.origins_W.size());
    for (uint32_t i = 0; i < c.num_points; ++i) {
      float p[3];
      c.Point(i, p);
      u.points.insert(u.points.end(), p, p + 3);
      u.line.push_back(line);
    }
    u.origins_W.emplace_back(c.origin_W[0], c.origin_W[1], c.origin_W[2]);
    u.line_kind.push_back(static_cast<uint8_t>(c.kind));
    u.captured_at = std::min(u.captured_at, now - c.sample_age);
    u.received[c.chunk_index] = 1;
    ++u.chunks_received;
  }
  if (u.chunks_received < u.chunk_count) return reply_ack(protocol::AckState::kReceiving);
  // Complete: hand it to the builder, unless it is still busy with the previous one (the sender
  // repeats any chunk of this update later to try again).
  if (builder_state_.load() != kIdle) return reply_ack(protocol::AckState::kBusy);
  const std::size_t n = reply_ack(protocol::AckState::kQueued);
  std::swap(receiving_, building_);
  building_.q = q_;
  building_.q_known = have_joints_;
  building_.completed_at = now;
  receiving_.active = false;
  builder_state_.store(kPending);
  builder_wake_.notify_one();
  return n;
}

}  // namespace craneguard
