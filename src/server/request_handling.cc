// CollisionService: one datagram in, its reply out. Authenticates and orders each request, answers
// joint states and report requests with a distance report, and status requests. RT path: no
// allocation, no lock, no throw.

#include "collision_service_internal.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "craneguard/server/message_auth.h"

namespace craneguard {

using protocol::Counter;
using protocol::MessageType;
using protocol::Reject;
using internal::FormatSender;
using internal::kBadPayload;
using internal::SecondsSince;

std::size_t CollisionService::Handle(const uint8_t* data, std::size_t size, uint64_t sender, double now, uint8_t* reply,
                                     std::size_t capacity) noexcept {
  ++counters_[static_cast<std::size_t>(Counter::kDatagrams)];
  AdoptBuiltWorld();
  protocol::Header h;
  const protocol::Reject r = protocol::DecodeHeader(data, size, &h);
  if (r != Reject::kNone) {
    char detail[96];
    if (r == Reject::kBadVersion)  // an old client (1: no MAC trailer; 2: no clearance bound) says which it is
      std::snprintf(detail, sizeof detail, "%zu bytes of protocol version %u, this server speaks version %u", size,
                    static_cast<unsigned>(data[4] | (data[5] << 8)), static_cast<unsigned>(protocol::kVersion));
    else
      std::snprintf(detail, sizeof detail, "%zu bytes", size);
    Reject(r, sender, detail);
    return 0;
  }
  // Authentication: a configured client's key, a matching MAC, a type its roles allow; then
  // freshness under that key, whatever address the datagram comes from.
  const int client = FindClient(h.key_id);
  if (client < 0) {
    char detail[64];
    std::snprintf(detail, sizeof detail, "key id %u", h.key_id);
    Reject(Reject::kUnknownKey, sender, detail);
    return 0;
  }
  const ClientConfig& who = config_.clients[static_cast<std::size_t>(client)];
  if (!auth::Verify(who.key, data, size)) {
    char detail[96];
    std::snprintf(detail, sizeof detail, "not under client '%.40s''s key", who.name.c_str());
    Reject(Reject::kBadMac, sender, detail);
    return 0;
  }
  uint32_t needs = 0;
  switch (h.type) {
    case MessageType::kJointState: needs = kRoleJointSensor; break;
    case MessageType::kReportRequest: needs = kRoleController; break;
    case MessageType::kEnvironmentChunk: needs = kRoleScanner; break;
    case MessageType::kStatusRequest: needs = 0; break;
    default: {
      Reject(Reject::kUnknownType, sender, "a server-to-client message type");
      return 0;
    }
  }
  if (needs != 0 && !(who.roles & needs)) {
    char detail[96];
    std::snprintf(detail, sizeof detail, "client '%.40s' may not send type %u", who.name.c_str(), static_cast<unsigned>(h.type));
    Reject(Reject::kWrongRole, sender, detail);
    return 0;
  }
  if (h.session == 0) {
    // The protocol has every sender choose a nonzero session: 0 is what "none heard yet" means in
    // peer_session, so a request carrying it would make that answer ambiguous.
    char detail[96];
    std::snprintf(detail, sizeof detail, "client '%.40s' sent session 0 (a sender's session is nonzero)", who.name.c_str());
    Reject(Reject::kBadPayload, sender, detail);
    return 0;
  }
  ClientState& state = clients_[static_cast<std::size_t>(client)];
  // Not fresh: a client that has not heard from this server run (its start, a server restart),
  // a datagram recorded in an earlier run, or a sequence not above the key's last (a replay, or
  // a client whose numbering fell behind another process using its key). Not acted on; answered
  // with this run's session and the sequence to beat, so a genuine client resynchronises at once
  // and a replayer learns nothing it can use. The answer is 88 bytes, a request at least 80:
  // nothing worth amplifying.
  const bool stale = h.peer_session != session_;
  if (stale || h.sequence <= state.last_sequence) {
    char detail[128];
    if (stale)
      std::snprintf(detail, sizeof detail, "client '%.40s' named session %08x: challenged", who.name.c_str(), h.peer_session);
    else
      std::snprintf(detail, sizeof detail, "client '%.40s': sequence %llu after %llu", who.name.c_str(),
                    static_cast<unsigned long long>(h.sequence), static_cast<unsigned long long>(state.last_sequence));
    Reject(stale ? Reject::kStaleSession : Reject::kReplayed, sender, detail);
    protocol::SessionChallenge challenge;
    challenge.request_sequence = h.sequence;
    challenge.last_sequence = state.last_sequence;
    const std::size_t n = protocol::EncodeSessionChallenge(ReplyHeader(h), challenge, reply, capacity);
    if (n > 0) auth::Seal(who.key, reply, n);
    return n;
  }
  if (h.session != state.session && ShouldLogKind(kLogSession)) {
    char from[32];
    FormatSender(sender, from, sizeof from);
    Log("client '%.40s' (%s): session %08x", who.name.c_str(), from, h.session);
  }
  state.session = h.session;
  state.last_sequence = h.sequence;
  state.last_seen = now;

  const uint8_t* payload = data + protocol::kHeaderSize;
  std::size_t n = 0;
  switch (h.type) {
    case MessageType::kJointState: n = HandleJointState(h, payload, now, reply, capacity); break;
    case MessageType::kReportRequest: n = HandleReportRequest(h, payload, now, reply, capacity); break;
    case MessageType::kEnvironmentChunk: n = HandleChunk(h, payload, now, reply, capacity); break;
    default: n = HandleStatus(h, payload, now, reply, capacity); break;
  }
  if (n == kBadPayload) {
    Reject(Reject::kBadPayload, sender, "payload layout");
    return 0;
  }
  if (n > 0) {
    auth::Seal(who.key, reply, n);
    ++counters_[static_cast<std::size_t>(Counter::kReplies)];
  }
  return n;
}

protocol::Header CollisionService::ReplyHeader(const protocol::Header& request) noexcept {
  protocol::Header h;
  h.session = session_;
  h.sequence = ++reply_sequence_;
  h.key_id = request.key_id;
  h.peer_session = request.session;
  return h;
}

int CollisionService::FindClient(uint32_t key_id) const noexcept {
  for (std::size_t i = 0; i < config_.clients.size(); ++i)
    if (config_.clients[i].key.id == key_id) return static_cast<int>(i);
  return -1;
}

void CollisionService::Reject(protocol::Reject reason, uint64_t sender, const char* detail) noexcept {
  const uint64_t n = ++rejected_[static_cast<std::size_t>(reason)];
  ++counters_[static_cast<std::size_t>(Counter::kRejected)];
  if (ShouldLog(n)) {
    char from[32];
    FormatSender(sender, from, sizeof from);
    Log("rejected a datagram from %s: %s%s%s (%llu of this kind so far)", from, protocol::ToString(reason), *detail ? ": " : "",
        detail, static_cast<unsigned long long>(n));
  }
}

std::size_t CollisionService::HandleJointState(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                                               std::size_t capacity) noexcept {
  protocol::JointState& m = joint_msg_;
  if (protocol::DecodeJointState(payload, h.payload_size, &m) != Reject::kNone) return kBadPayload;
  ++counters_[static_cast<std::size_t>(Counter::kJointStates)];
  bool valid = m.num_positions == q_.size() && std::isfinite(m.sample_age) && m.sample_age >= 0;
  // A value outside the model's limits (beyond the tolerance) is a broken sensor or a forger's
  // guess, never a pose to compute distances for: invalid_joints, stop.
  int bad = -1;
  for (int i = 0; valid && i < m.num_positions; ++i) {
    const double v = m.q[static_cast<std::size_t>(i)];
    valid = std::isfinite(v) && v >= q_lower_[i] && v <= q_upper_[i];
    if (!valid) bad = i;
  }
  const protocol::Header out = ReplyHeader(h);
  if (!valid) {
    const uint64_t count = ++counters_[static_cast<std::size_t>(Counter::kInvalidJoints)];
    if (ShouldLog(count)) {
      if (bad >= 0)
        Log("joint state %llu rejected: q[%d] = %g is outside [%g, %g] (the model's limits and limits.joint_limit_tolerance)",
            static_cast<unsigned long long>(h.sequence), bad, m.q[static_cast<std::size_t>(bad)], q_lower_[bad], q_upper_[bad]);
      else
        Log("joint state %llu rejected: %d positions (the model has %d) or sample age %g s", static_cast<unsigned long long>(h.sequence),
            m.num_positions, static_cast<int>(q_.size()), m.sample_age);
    }
    PairlessReport(now, h.sequence, m.send_time_ns, protocol::kInvalidJoints | CurrentFlags(now));
    return protocol::EncodeDistanceReport(out, report_, reply, capacity);
  }
  for (int i = 0; i < m.num_positions; ++i) q_[i] = m.q[static_cast<std::size_t>(i)];
  have_joints_ = true;
  joint_sequence_ = h.sequence;
  joint_received_at_ = now;
  joint_sample_age_ = m.sample_age;
  Query(now, h.sequence, m.send_time_ns);
  return protocol::EncodeDistanceReport(out, report_, reply, capacity);
}

std::size_t CollisionService::HandleReportRequest(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                                                  std::size_t capacity) noexcept {
  protocol::TimeRequest m;
  if (protocol::DecodeTimeRequest(payload, h.payload_size, &m) != Reject::kNone) return kBadPayload;
  ++counters_[static_cast<std::size_t>(Counter::kReportRequests)];
  const protocol::Header out = ReplyHeader(h);
  if (!have_joints_) {
    PairlessReport(now, h.sequence, m.send_time_ns, CurrentFlags(now));
  } else {
    Query(now, h.sequence, m.send_time_ns);
  }
  return protocol::EncodeDistanceReport(out, report_, reply, capacity);
}

void CollisionService::PairlessReport(double now, uint64_t request_sequence, uint64_t request_time_ns, uint32_t flags) noexcept {
  report_.request_sequence = request_sequence;
  report_.request_send_time_ns = request_time_ns;
  report_.flags = flags;
  report_.num_pairs = 0;
  report_.environment_version = current_->version;
  report_.query_time = 0;
  report_.joint_sequence = joint_sequence_;
  report_.joint_age = have_joints_ ? joint_sample_age_ + (now - joint_received_at_) : std::nan("");
  report_.environment_age = now - current_->data_time;
  report_.nearest_arrival = std::numeric_limits<double>::infinity();
  report_.separation = separation_kept_ ? separation_.separation : std::nan("");
}

void CollisionService::Query(double now, uint64_t request_sequence, uint64_t request_time_ns) noexcept {
  const auto t0 = std::chrono::steady_clock::now();
  WorldSet& set = *current_;
  uint32_t flags = 0;
  const WorldStatus world_status = set.world->Update(q_);
  if (world_status == WorldStatus::kBudgetExhausted) flags |= protocol::kBudgetExhausted;
  else if (world_status != WorldStatus::kOk) flags |= protocol::kBackendError;
  const auto& results = set.world->results();
  // The certified bound, not the point distance: the steel may be nearer than the points.
  if (std::isfinite(config_.limits.min_clearance) && !(MinClearanceLowerBound(results) >= config_.limits.min_clearance))
    flags |= protocol::kClearanceLow;
  const auto& pairs = set.world->pairs();
  if (set.monitor) CheckWithMonitor(set, results);
  // Speed and separation: stop while a watched link is within S of anything that arrived where a
  // scan saw nothing; clear again once it has been clear for people.resume_after.
  double nearest_arrival = std::numeric_limits<double>::infinity();
  if (set.people) {
    int link = -1;
    Eigen::Vector3f cell = Eigen::Vector3f::Zero();
    bool hidden = false;
    nearest_arrival = set.people->Nearest(set.world->kinematics(), &link, &cell, &hidden);
    if (nearest_arrival < separation_.separation) {
      if (!protective_stop_) {
        ++counters_[static_cast<std::size_t>(Counter::kProtectiveStops)];
        Log("protective stop: link '%.40s' %.3f m from %s at (%.2f, %.2f, %.2f), within the separation %.3f m",
            model_->link(link).name.c_str(), nearest_arrival, hidden ? "unobserved space that could hide a person" : "something that arrived",
            cell.x(), cell.y(), cell.z(), separation_.separation);
      }
      protective_stop_ = true;
      clear_since_ = now;
    } else if (protective_stop_ && now - clear_since_ >= config_.scenario.people.resume_after) {
      protective_stop_ = false;
      Log("protective stop ended: every link clear of the separation for %.2f s", now - clear_since_);
    }
  }
  ++cycle_;
  const double dt = SecondsSince(t0);
  last_query_time_ = dt;
  max_query_time_ = std::max(max_query_time_, dt);
  last_deadline_missed_ = dt > config_.limits.query_deadline;
  if (last_deadline_missed_) {
    const uint64_t count = ++counters_[static_cast<std::size_t>(Counter::kDeadlineMisses)];
    if (ShouldLog(count))
      Log("query took %.3f ms, over the %.3f ms deadline (%llu misses so far)", dt * 1e3, config_.limits.query_deadline * 1e3,
          static_cast<unsigned long long>(count));
  }
  flags |= CurrentFlags(now);

  report_.request_sequence = request_sequence;
  report_.request_send_time_ns = request_time_ns;
  report_.flags = flags;
  report_.environment_version = set.version;
  report_.joint_age = joint_sample_age_ + (now - joint_received_at_);
  report_.environment_age = now - set.data_time;
  report_.query_time = dt;
  report_.joint_sequence = joint_sequence_;
  report_.nearest_arrival = nearest_arrival;
  report_.separation = separation_kept_ ? separation_.separation : std::nan("");
  report_.num_pairs = static_cast<uint16_t>(pairs.size());
  const KinematicsData& kin = set.world->kinematics();
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const PairResult& r = results[i];
    protocol::PairRecord& rec = report_.pairs[i];
    rec.status = static_cast<uint8_t>(r.status);
    rec.flags = disagreeing_[i] ? 1 : 0;
    rec.distance = r.distance;
    rec.clearance_terms = r.clearance_terms;
    rec.clearance_lower_bound = r.clearance_lower_bound_m;
    for (int k = 0; k < 3; ++k) {
      rec.p_WCa[static_cast<std::size_t>(k)] = r.p_WCa[k];
      rec.p_WCb[static_cast<std::size_t>(k)] = r.p_WCb[k];
      rec.nhat_BA_W[static_cast<std::size_t>(k)] = r.nhat_BA_W[k];
    }
    rec.data_age = std::nan("");
    if (live_ && pairs[i].link_b < 0) {
      // The newest scan data in the region the link is near: its box posed in W, grown by the margin.
      const Aabb& box_L = link_box_L_[static_cast<std::size_t>(pairs[i].link_a)];
      const Eigen::Isometry3d& X_WL = kin.X_WL[static_cast<std::size_t>(pairs[i].link_a)];
      Aabb box_W{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
                 Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner((c & 1) ? box_L.max.x() : box_L.min.x(), (c & 2) ? box_L.max.y() : box_L.min.y(),
                                     (c & 4) ? box_L.max.z() : box_L.min.z());
        const Eigen::Vector3d p = X_WL * corner;
        box_W.min = box_W.min.cwiseMin(p);
        box_W.max = box_W.max.cwiseMax(p);
      }
      const double newest = set.observed.NewestIn(box_W.Inflated(pairs[i].margin));
      rec.data_age = std::isfinite(newest) ? (now - start_time_) - newest : std::numeric_limits<double>::infinity();
    }
  }
}

void CollisionService::GetStatus(double now, protocol::StatusReply* out) noexcept {
  out->uptime = now - start_time_;
  out->flags = CurrentFlags(now);
  out->environment_version = current_->version;
  out->joint_age = have_joints_ ? joint_sample_age_ + (now - joint_received_at_) : std::nan("");
  out->environment_age = now - current_->data_time;
  out->last_query_time = last_query_time_;
  out->max_query_time = max_query_time_;
  for (std::size_t i = 0; i < counters_.size(); ++i) out->counters[i] = counters_[i].load(std::memory_order_relaxed);
  out->counters[static_cast<std::size_t>(Counter::kEnvironmentUpdates)] = environment_updates_.load();
  for (std::size_t i = 0; i < rejected_.size(); ++i) out->rejected[i] = rejected_[i].load(std::memory_order_relaxed);
  out->num_positions = static_cast<uint16_t>(q_.size());
  out->num_pairs = static_cast<uint16_t>(current_->world->pairs().size());
  out->names = names_;
  out->names_size = names_size_;
}

std::size_t CollisionService::HandleStatus(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                                           std::size_t capacity) noexcept {
  protocol::TimeRequest m;
  if (protocol::DecodeTimeRequest(payload, h.payload_size, &m) != Reject::kNone) return kBadPayload;
  GetStatus(now, &status_);
  status_.request_sequence = h.sequence;
  status_.request_send_time_ns = m.send_time_ns;
  const protocol::Header out = ReplyHeader(h);
  return protocol::EncodeStatusReply(out, status_, reply, capacity);
}

}  // namespace craneguard
