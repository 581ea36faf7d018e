#include "craneguard/server/collision_service.h"

#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <random>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard {

using protocol::Counter;
using protocol::MessageType;
using protocol::Reject;

struct CollisionService::WorldSet {
  std::shared_ptr<const EnvironmentModel> environment;
  std::unique_ptr<CollisionWorld> world;
  std::unique_ptr<CollisionWorld> monitor;
  uint32_t version = 0;
  double data_time = 0;  // steady s when the newest data in it arrived
};

namespace {

// The monitor's rule: two diverse answers for the same pair agree when both are within the
// margin and differ by at most `bound`, or when neither sees anything nearer than margin − bound.
bool Disagree(const PairResult& a, const PairResult& b, double margin, double bound) {
  auto answered = [](const PairResult& r) {
    return r.status == DistanceStatus::kWithinMargin || r.status == DistanceStatus::kBeyondMargin;
  };
  if (!answered(a) || !answered(b)) return true;
  const bool wa = a.within_margin(), wb = b.within_margin();
  if (wa && wb) return std::abs(a.distance - b.distance) > bound;
  if (wa) return a.distance < margin - bound;
  if (wb) return b.distance < margin - bound;
  return false;
}

void FormatSender(uint64_t sender, char* out, std::size_t size) {
  std::snprintf(out, size, "%u.%u.%u.%u:%u", static_cast<unsigned>((sender >> 40) & 255), static_cast<unsigned>((sender >> 32) & 255),
                static_cast<unsigned>((sender >> 24) & 255), static_cast<unsigned>((sender >> 16) & 255),
                static_cast<unsigned>(sender & 0xffff));
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

CollisionService::CollisionService(const ServerConfig& config, const Scene* scene) : config_(config) {
  model_ = std::make_shared<const RobotModel>(LoadUrdf(config_.scenario.model));
  CG_THROW_UNLESS(model_->num_positions() <= protocol::kMaxPositions,
                  config_.scenario.model + ": more joints than the protocol carries (" + std::to_string(protocol::kMaxPositions) + ")");
  const Scene loaded = scene ? *scene : LoadScene(config_.scenario.scene);
  environment_options_ = ScenarioEnvironmentOptions(config_.scenario, loaded);
  EnvironmentModel initial = BuildScenarioEnvironment(config_.scenario, loaded);
  start_time_ = SteadySeconds();
  live_environment_ = std::make_unique<LiveEnvironment>(std::move(initial), environment_options_);
  current_ = BuildWorldSet(live_environment_->Current());
  current_->version = next_version_++;
  current_->data_time = start_time_;
  const CollisionWorld& world = *current_->world;
  CG_THROW_UNLESS(world.pairs().size() <= static_cast<std::size_t>(protocol::kMaxPairs),
                  config_.file + ": more pairs than the protocol carries");
  for (int l = 0; l < model_->num_links(); ++l)
    if (const LinkCloud* c = world.link_cloud(l)) crane_clouds_.push_back(*c);

  // The names block of the status reply: backends, then pairs.
  auto add_name = [&](const std::string& n) {
    CG_THROW_UNLESS(names_size_ + n.size() + 1 <= names_.size(), config_.file + ": too many pair names for a status reply");
    std::copy(n.begin(), n.end(), names_.begin() + names_size_);
    names_size_ += static_cast<uint32_t>(n.size());
    names_[names_size_++] = '\0';
  };
  add_name(world.backend().name());
  add_name(current_->monitor ? current_->monitor->backend().name() : "");
  for (const auto& p : world.pairs()) add_name(p.name);

  q_ = Eigen::VectorXd::Zero(model_->num_positions());
  senders_.resize(static_cast<std::size_t>(config_.max_clients));
  disagreeing_.assign(world.pairs().size(), 0);
  for (UpdateBuffer* u : {&receiving_, &building_}) {
    u->received.assign(65536, 0);
    u->points.reserve(3 * config_.max_update_points);
    u->line.reserve(config_.max_update_points);
    u->origins_W.reserve(65536);
    u->q = q_;
  }
  std::random_device rd;
  session_ = static_cast<uint32_t>(rd()) | 1u;
  builder_ = std::thread([this] { BuilderLoop(); });
}

CollisionService::~CollisionService() {
  builder_state_.store(kStop);
  builder_wake_.notify_one();
  if (builder_.joinable()) builder_.join();
  FlushLog();
  delete built_.exchange(nullptr);
  delete retired_.exchange(nullptr);
}

std::unique_ptr<CollisionService::WorldSet> CollisionService::BuildWorldSet(std::shared_ptr<const EnvironmentModel> environment) const {
  auto set = std::make_unique<WorldSet>();
  const ObjectGeometry geometry{"environment", environment->cloud, nullptr, environment->octree, environment->bound.Total()};
  set->world = std::make_unique<CollisionWorld>(*model_, config_.scenario.collision, geometry, CreateBackend(config_.scenario.distance));
  if (config_.monitor.enabled)
    set->monitor = std::make_unique<CollisionWorld>(*model_, config_.scenario.collision, geometry, CreateBackend(config_.monitor.distance));
  set->environment = std::move(environment);
  return set;
}

const CollisionWorld& CollisionService::world() const { return *current_->world; }
uint32_t CollisionService::environment_version() const { return current_->version; }

void CollisionService::Log(const char* format, ...) noexcept {
  // The service thread never writes to the sink itself (stdio locks): the line goes into a
  // fixed ring that the builder thread drains. A full ring drops lines and counts them.
  const uint32_t head = log_head_.load(std::memory_order_relaxed);
  if (head - log_tail_.load(std::memory_order_acquire) >= kLogLines) {
    log_dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  va_list args;
  va_start(args, format);
  std::vsnprintf(log_ring_[head % kLogLines].data(), kLogLineSize, format, args);
  va_end(args);
  log_head_.store(head + 1, std::memory_order_release);
}

void CollisionService::LogNow(const char* format, ...) noexcept {
  char line[kLogLineSize];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  std::lock_guard<std::mutex> lock(log_mutex_);
  Emit(line);
}

void CollisionService::Emit(const char* line) noexcept {
  if (log_) log_(log_context_, line);
  else std::fprintf(stderr, "craneguard serve: %s\n", line);
}

void CollisionService::FlushLog() noexcept {
  std::lock_guard<std::mutex> lock(log_mutex_);
  const uint32_t head = log_head_.load(std::memory_order_acquire);
  uint32_t tail = log_tail_.load(std::memory_order_relaxed);
  for (; tail != head; ++tail) Emit(log_ring_[tail % kLogLines].data());
  log_tail_.store(tail, std::memory_order_release);
  const uint64_t dropped = log_dropped_.exchange(0);
  if (dropped > 0) {
    char line[96];
    std::snprintf(line, sizeof line, "%llu log lines dropped (the log could not keep up)", static_cast<unsigned long long>(dropped));
    Emit(line);
  }
}

protocol::Header CollisionService::ReplyHeader() noexcept {
  protocol::Header h;
  h.session = session_;
  h.sequence = ++reply_sequence_;
  return h;
}

bool CollisionService::ShouldLog(uint64_t count) const noexcept {
  return count <= static_cast<uint64_t>(config_.log_first) || count % static_cast<uint64_t>(config_.log_every) == 0;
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

bool CollisionService::AcceptSequence(uint64_t sender, const protocol::Header& h, double now) noexcept {
  Sender* slot = nullptr;
  Sender* oldest = &senders_[0];
  for (Sender& s : senders_) {
    if (s.last_seen >= 0 && s.id == sender) {
      slot = &s;
      break;
    }
    if (s.last_seen < oldest->last_seen) oldest = &s;
  }
  if (slot && slot->session == h.session) {
    if (h.sequence <= slot->last_sequence) {
      char detail[96];
      std::snprintf(detail, sizeof detail, "sequence %llu after %llu in session %08x", static_cast<unsigned long long>(h.sequence),
                    static_cast<unsigned long long>(slot->last_sequence), h.session);
      Reject(Reject::kReplayed, sender, detail);
      return false;
    }
  } else {
    // A new sender, or a sender that restarted (a new session): its numbering starts afresh.
    if (!slot) slot = oldest;
    slot->id = sender;
    slot->session = h.session;
  }
  slot->last_sequence = h.sequence;
  slot->last_seen = now;
  return true;
}

void CollisionService::AdoptBuiltWorld() noexcept {
  if (built_.load(std::memory_order_acquire) == nullptr) return;
  WorldSet* fresh = built_.exchange(nullptr, std::memory_order_acq_rel);
  if (!fresh) return;
  WorldSet* old = current_.release();
  current_.reset(fresh);
  std::fill(disagreeing_.begin(), disagreeing_.end(), 0);
  disagreeing_pairs_ = 0;
  // The builder thread frees the old world, so the service thread does not pay for it.
  delete retired_.exchange(old);
  builder_wake_.notify_one();
}

uint32_t CollisionService::CurrentFlags(double now) const noexcept {
  uint32_t flags = 0;
  if (!have_joints_) flags |= protocol::kNoJoints;
  else if (joint_sample_age_ + (now - joint_received_at_) > config_.limits.joint_max_age) flags |= protocol::kStaleJoints;
  if (config_.limits.environment_max_age > 0 && now - current_->data_time > config_.limits.environment_max_age)
    flags |= protocol::kStaleEnvironment;
  if (disagreeing_pairs_ > 0) flags |= protocol::kDisagreement;
  if (last_deadline_missed_) flags |= protocol::kDeadlineMissed;
  return flags;
}

namespace {
// What a handler returns instead of a reply size when it did not answer.
constexpr std::size_t kBadPayload = static_cast<std::size_t>(-1);  // the payload did not decode
constexpr std::size_t kReplayed = static_cast<std::size_t>(-2);    // already counted and logged
}  // namespace

std::size_t CollisionService::Handle(const uint8_t* data, std::size_t size, uint64_t sender, double now, uint8_t* reply,
                                     std::size_t capacity) noexcept {
  ++counters_[static_cast<std::size_t>(Counter::kDatagrams)];
  AdoptBuiltWorld();
  protocol::Header h;
  const protocol::Reject r = protocol::DecodeHeader(data, size, &h);
  if (r != Reject::kNone) {
    char detail[64];
    std::snprintf(detail, sizeof detail, "%zu bytes", size);
    Reject(r, sender, detail);
    return 0;
  }
  const uint8_t* payload = data + protocol::kHeaderSize;
  std::size_t n = 0;
  switch (h.type) {
    case MessageType::kJointState: n = HandleJointState(h, payload, sender, now, reply, capacity); break;
    case MessageType::kReportRequest: n = HandleReportRequest(h, payload, sender, now, reply, capacity); break;
    case MessageType::kEnvironmentChunk: n = HandleChunk(h, payload, sender, now, reply, capacity); break;
    case MessageType::kStatusRequest: n = HandleStatus(h, payload, sender, now, reply, capacity); break;
    default: {
      Reject(Reject::kUnknownType, sender, "a server-to-client message type");
      return 0;
    }
  }
  if (n == kBadPayload) {
    Reject(Reject::kBadPayload, sender, "payload layout");
    return 0;
  }
  if (n == kReplayed) return 0;
  if (n > 0) ++counters_[static_cast<std::size_t>(Counter::kReplies)];
  return n;
}

std::size_t CollisionService::HandleJointState(const protocol::Header& h, const uint8_t* payload, uint64_t sender, double now, uint8_t* reply,
                                               std::size_t capacity) noexcept {
  protocol::JointState& m = joint_msg_;
  if (protocol::DecodeJointState(payload, h.payload_size, &m) != Reject::kNone) return kBadPayload;
  if (!AcceptSequence(sender, h, now)) return kReplayed;
  ++counters_[static_cast<std::size_t>(Counter::kJointStates)];
  bool valid = m.num_positions == q_.size() && std::isfinite(m.sample_age) && m.sample_age >= 0;
  for (int i = 0; valid && i < m.num_positions; ++i) valid = std::isfinite(m.q[static_cast<std::size_t>(i)]);
  const protocol::Header out = ReplyHeader();
  if (!valid) {
    const uint64_t count = ++counters_[static_cast<std::size_t>(Counter::kInvalidJoints)];
    if (ShouldLog(count))
      Log("joint state %llu rejected: %d positions (the model has %d), sample age %g s, or a value that is not finite",
          static_cast<unsigned long long>(h.sequence), m.num_positions, static_cast<int>(q_.size()), m.sample_age);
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

std::size_t CollisionService::HandleReportRequest(const protocol::Header& h, const uint8_t* payload, uint64_t sender, double now, uint8_t* reply,
                                                  std::size_t capacity) noexcept {
  protocol::TimeRequest m;
  if (protocol::DecodeTimeRequest(payload, h.payload_size, &m) != Reject::kNone) return kBadPayload;
  if (!AcceptSequence(sender, h, now)) return kReplayed;
  ++counters_[static_cast<std::size_t>(Counter::kReportRequests)];
  const protocol::Header out = ReplyHeader();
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
}

void CollisionService::Query(double now, uint64_t request_sequence, uint64_t request_time_ns) noexcept {
  const auto t0 = std::chrono::steady_clock::now();
  WorldSet& set = *current_;
  uint32_t flags = 0;
  if (set.world->Update(q_) != WorldStatus::kOk) flags |= protocol::kBackendError;
  const auto& results = set.world->results();
  // The certified bound, not the point distance: the steel may be nearer than the points.
  if (std::isfinite(config_.limits.min_clearance) && !(MinClearanceLowerBound(results) >= config_.limits.min_clearance))
    flags |= protocol::kClearanceLow;
  const auto& pairs = set.world->pairs();
  if (set.monitor) {
    const int every = config_.monitor.every;
    const int offset = static_cast<int>(cycle_ % static_cast<uint64_t>(every));
    set.monitor->UpdateSubset(q_, offset, every);
    const auto& checked = set.monitor->results();
    for (std::size_t i = static_cast<std::size_t>(offset); i < pairs.size(); i += static_cast<std::size_t>(every)) {
      ++counters_[static_cast<std::size_t>(Counter::kMonitorChecks)];
      const bool disagree = Disagree(results[i], checked[i], pairs[i].margin, config_.monitor.bound);
      if (disagree && !disagreeing_[i]) {
        ++counters_[static_cast<std::size_t>(Counter::kDisagreements)];
        Log("disagreement on %s: %s says %s %.6f m, monitor %s says %s %.6f m (bound %g m)", pairs[i].name.c_str(),
            set.world->backend().name().c_str(), ToString(results[i].status), results[i].distance,
            set.monitor->backend().name().c_str(), ToString(checked[i].status), checked[i].distance, config_.monitor.bound);
      }
      if (disagree != static_cast<bool>(disagreeing_[i])) disagreeing_pairs_ += disagree ? 1 : -1;
      disagreeing_[i] = disagree ? 1 : 0;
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
  report_.num_pairs = static_cast<uint16_t>(pairs.size());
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
  }
}

std::size_t CollisionService::HandleChunk(const protocol::Header& h, const uint8_t* payload, uint64_t sender, double now, uint8_t* reply,
                                          std::size_t capacity) noexcept {
  protocol::EnvironmentChunk c;
  if (protocol::DecodeEnvironmentChunk(payload, h.payload_size, &c) != Reject::kNone) return kBadPayload;
  for (uint32_t i = 0; i < c.num_points; ++i) {
    float p[3];
    c.Point(i, p);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return kBadPayload;
  }
  if (!AcceptSequence(sender, h, now)) return kReplayed;
  ++counters_[static_cast<std::size_t>(Counter::kEnvironmentChunks)];
  UpdateBuffer& u = receiving_;
  protocol::EnvironmentAck ack;
  ack.update_id = c.update_id;
  ack.chunk_count = c.chunk_count;
  auto reply_ack = [&](protocol::AckState state) {
    ack.state = state;
    ack.chunks_received = u.active && u.update_id == c.update_id && u.sender == sender ? u.chunks_received : 0;
    ack.environment_version = current_->version;
    return protocol::EncodeEnvironmentAck(ReplyHeader(), ack, reply, capacity);
  };
  // An update is one sender's: ids are chosen by each sender, so the same id from another
  // sender is another update.
  if (!u.active || u.update_id != c.update_id || u.sender != sender) {
    if (u.active)
      Log("environment update %u abandoned with %u of %u chunks: update %u started", u.update_id, u.chunks_received, u.chunk_count,
          c.update_id);
    u.active = true;
    u.sender = sender;
    u.update_id = c.update_id;
    u.mode = c.mode;
    u.chunk_count = c.chunk_count;
    u.chunks_received = 0;
    std::fill(u.received.begin(), u.received.begin() + c.chunk_count, 0);
    u.points.clear();
    u.line.clear();
    u.origins_W.clear();
  }
  if (c.chunk_count != u.chunk_count || c.mode != u.mode) {
    Log("environment update %u: chunk %u says %u chunks (mode %u), the update has %u (mode %u): rejected", c.update_id, c.chunk_index,
        c.chunk_count, static_cast<unsigned>(c.mode), u.chunk_count, static_cast<unsigned>(u.mode));
    return reply_ack(protocol::AckState::kRejected);
  }
  if (!u.received[c.chunk_index]) {
    if (u.points.size() / 3 + c.num_points > config_.max_update_points) {
      Log("environment update %u rejected: more than %zu points (server.max_update_points)", c.update_id, config_.max_update_points);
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
  building_.completed_at = now;
  receiving_.active = false;
  builder_state_.store(kPending);
  builder_wake_.notify_one();
  return n;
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

std::size_t CollisionService::HandleStatus(const protocol::Header& h, const uint8_t* payload, uint64_t sender, double now, uint8_t* reply,
                                           std::size_t capacity) noexcept {
  protocol::TimeRequest m;
  if (protocol::DecodeTimeRequest(payload, h.payload_size, &m) != Reject::kNone) return kBadPayload;
  if (!AcceptSequence(sender, h, now)) return kReplayed;
  GetStatus(now, &status_);
  status_.request_sequence = h.sequence;
  status_.request_send_time_ns = m.send_time_ns;
  const protocol::Header out = ReplyHeader();
  return protocol::EncodeStatusReply(out, status_, reply, capacity);
}

void CollisionService::BuilderLoop() {
  KinematicsData kinematics(*model_);
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(builder_mutex_);
      builder_wake_.wait_for(lock, std::chrono::milliseconds(20),
                             [&] { return builder_state_.load() != kIdle || retired_.load() != nullptr; });
    }
    delete retired_.exchange(nullptr);
    FlushLog();
    const int state = builder_state_.load();
    if (state == kStop) return;
    if (state != kPending) continue;
    builder_state_.store(kBuilding);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      Scan scan;
      scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(building_.points.data(), 3,
                                                               static_cast<Eigen::Index>(building_.points.size() / 3));
      scan.line = building_.line;
      scan.origins_W = building_.origins_W;
      scan.encoder_angle.assign(scan.origins_W.size(), 0.0);
      scan.rays = scan.points.size();
      // The crane as it stood when the scan arrived, so its own returns are filtered out.
      PointCloud crane_W;
      if (ComputeForwardKinematics(*model_, building_.q, &kinematics) == KinematicsStatus::kOk) {
        std::size_t total = 0;
        for (const auto& c : crane_clouds_) total += c.surface.cloud.size();
        crane_W.points.resize(3, static_cast<Eigen::Index>(total));
        Eigen::Index k = 0;
        for (const auto& c : crane_clouds_) {
          const Eigen::Isometry3f X_WL = kinematics.X_WL[static_cast<std::size_t>(c.link)].cast<float>();
          for (Eigen::Index i = 0; i < c.surface.cloud.points.cols(); ++i) crane_W.points.col(k++) = X_WL * c.surface.cloud.points.col(i);
        }
      }
      if (building_.mode == protocol::ChunkMode::kReplace)
        live_environment_ = std::make_unique<LiveEnvironment>(BuildEnvironment(scan, environment_options_, &crane_W), environment_options_);
      else
        live_environment_->Merge(scan, &crane_W);
      const auto environment = live_environment_->Current();
      CG_THROW_UNLESS(!environment->cloud.empty(), "the new environment has no points in the working area");
      auto set = BuildWorldSet(environment);
      set->version = next_version_++;
      set->data_time = building_.completed_at;
      const std::size_t points = environment->cloud.size();
      delete built_.exchange(set.release(), std::memory_order_acq_rel);  // an unadopted older one is dropped
      environment_updates_.fetch_add(1);
      LogNow("environment update %u (%s, %zu scan points) built in %.3f s: %zu environment points", building_.update_id,
          building_.mode == protocol::ChunkMode::kReplace ? "replace" : "merge", building_.points.size() / 3, SecondsSince(t0), points);
    } catch (const std::exception& e) {
      LogNow("environment update %u rejected: %s", building_.update_id, e.what());
    }
    int expected = kBuilding;
    builder_state_.compare_exchange_strong(expected, kIdle);
  }
}

}  // namespace craneguard
