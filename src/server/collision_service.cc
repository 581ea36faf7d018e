#include "craneguard/server/collision_service.h"

#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <random>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/message_auth.h"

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
  CG_THROW_UNLESS(!config_.clients.empty(), config_.file + ": no clients (server.clients): nobody could talk to the server");
  clients_.resize(config_.clients.size());
  for (const ClientConfig& c : config_.clients)
    if (c.key.demo)
      LogNow("client '%s' uses the DEMO key %s: anyone with craneguard's source can forge its datagrams; make your own keys "
             "(craneguard keygen) for a real crane", c.name.c_str(), c.key.file.c_str());
  q_lower_ = model_->lower_limits().array() - config_.limits.joint_limit_tolerance;
  q_upper_ = model_->upper_limits().array() + config_.limits.joint_limit_tolerance;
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
  const ObjectGeometry geometry = EnvironmentGeometry(*environment);
  set->world = std::make_unique<CollisionWorld>(*model_, config_.scenario.collision, geometry, CreateBackend(config_.scenario.distance));
  set->world->SetMappedVolume(environment->mapped_volume_W);
  if (config_.monitor.enabled) {
    set->monitor = std::make_unique<CollisionWorld>(*model_, config_.scenario.collision, geometry, CreateBackend(config_.monitor.distance));
    set->monitor->SetMappedVolume(environment->mapped_volume_W);
  }
  set->environment = std::move(environment);
  return set;
}

const CollisionWorld& CollisionService::world() const { return *current_->world; }
uint32_t CollisionService::environment_version() const { return current_->version; }
const EnvironmentModel& CollisionService::environment() const { return *current_->environment; }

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
}  // namespace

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
        if (ShouldLogKind(kLogDisagreement)) Log("disagreement on %s: %s says %s %.6f m, monitor %s says %s %.6f m (bound %g m)", pairs[i].name.c_str(),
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
      // The new environment is checked before it replaces the live one: empty or larger than
      // server.max_environment_points, the update is rejected and the environment stays.
      const std::shared_ptr<const EnvironmentModel> previous = live_environment_->Current();
      auto check = [&](const EnvironmentModel& e) {
        if (e.cloud.empty()) throw LoadError("environment update", "the new environment has no points in the working area");
        if (e.cloud.size() > config_.max_environment_points)
          throw LoadError("environment update", "the new environment would have " + std::to_string(e.cloud.size()) +
                                                    " points, more than server.max_environment_points (" +
                                                    std::to_string(config_.max_environment_points) + ")");
      };
      if (building_.mode == protocol::ChunkMode::kReplace) {
        EnvironmentModel replaced = BuildEnvironment(scan, environment_options_, &crane_W);
        check(replaced);
        live_environment_ = std::make_unique<LiveEnvironment>(std::move(replaced), environment_options_);
      } else {
        live_environment_->Merge(scan, &crane_W);
        try {
          check(*live_environment_->Current());
        } catch (...) {
          live_environment_ = std::make_unique<LiveEnvironment>(EnvironmentModel(*previous), environment_options_);
          throw;
        }
      }
      const auto environment = live_environment_->Current();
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
