#include "craneguard/server/collision_service.h"

#include <algorithm>
#include <chrono>
#include <limits>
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
  // With a live map: scans merged into it so far, when each part of it was last observed (s
  // since the service started), and the separation check with the arrivals as this version has them.
  uint64_t scans = 0;
  ObservationTimes observed;
  std::unique_ptr<PeopleSeparation> people;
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
  live_ = config_.scenario.perception.enabled;
  EnvironmentModel initial;
  if (live_) {
    // Nothing observed yet: the world starts with one point far outside the working area, and
    // every report says stale_environment until the first scan is merged.
    initial.cloud.points = (loaded.processing.working_area.max.array() + 1e3).cast<float>().matrix();
    initial.mapped_volume_W = loaded.processing.working_area;
  } else {
    initial = BuildScenarioEnvironment(config_.scenario, loaded);
  }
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
  link_box_L_.assign(static_cast<std::size_t>(model_->num_links()), Aabb{});
  for (const LinkCloud& c : crane_clouds_)
    link_box_L_[static_cast<std::size_t>(c.link)] = Aabb::Of(c.surface.cloud.points).Inflated(c.surface.covering_radius_m);
  for (const WatchedPair& p : world.pairs())
    if (p.link_b < 0 && std::find(watched_links_.begin(), watched_links_.end(), p.link_a) == watched_links_.end())
      watched_links_.push_back(p.link_a);
  if (live_) {
    const PerceptionParams& perception = config_.scenario.perception;
    std::vector<const LinkCloud*> clouds;
    for (const LinkCloud& c : crane_clouds_) clouds.push_back(&c);
    live_map_ = std::make_unique<LiveMap>(loaded.processing.working_area, perception.MapOptions(), clouds, PerceptionRangeNoise(perception, loaded));
    for (const Aabb& box : loaded.declared_free) live_map_->space().DeclareFree(box);
    if (config_.scenario.people.enabled) {
      separation_ = ScenarioSeparation(config_.scenario);
      separation_kept_ = true;
      people_template_ = std::make_unique<PeopleSeparation>(*model_, watched_links_, loaded.people_zones);
    }
  }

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
    u->line_kind.reserve(65536);
    u->q = q_;
  }
  std::random_device rd;
  session_ = static_cast<uint32_t>(rd()) | 1u;
  // The builder's kinematics are made here, not on its thread: a thread that starts late (a busy
  // machine) would otherwise allocate them while the service already answers its first cycles.
  auto kinematics = std::make_unique<KinematicsData>(*model_);
  builder_ = std::thread([this, k = std::move(kinematics)] { BuilderLoop(k.get()); });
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
  if (live_ && current_->scans == 0) flags |= protocol::kStaleEnvironment;  // a live map nothing was merged into
  if (protective_stop_) flags |= protocol::kProtectiveStop;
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

void CollisionService::BuilderLoop(KinematicsData* kinematics_data) {
  KinematicsData& kinematics = *kinematics_data;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(builder_mutex_);
      builder_wake_.wait_for(lock, std::chrono::milliseconds(20),
                             [&] { return builder_state_.load() != kIdle || retired_.load() != nullptr; });
    }
    if (WorldSet* old = retired_.exchange(nullptr)) {
      // With a live map the next version's world is this one with the new environment (its
      // crane's clouds are kept: sampling them again would take longer than the merge).
      if (live_ && !spare_) spare_.reset(old);
      else delete old;
    }
    FlushLog();
    const int state = builder_state_.load();
    if (state == kStop) return;
    if (state != kPending) continue;
    builder_state_.store(kBuilding);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      if (live_) {
        MergeIntoLiveMap(&kinematics);
      } else {
      Scan scan = BuiltScan(false);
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
      }
    } catch (const std::exception& e) {
      LogNow("environment update %u rejected: %s", building_.update_id, e.what());
    }
    int expected = kBuilding;
    builder_state_.compare_exchange_strong(expected, kIdle);
  }
}

Scan CollisionService::BuiltScan(bool free_beams) const {
  Scan scan;
  std::vector<float> xyz;
  xyz.reserve(building_.points.size());
  for (std::size_t i = 0; i < building_.line.size(); ++i) {
    const int32_t line = building_.line[i];
    const Eigen::Vector3f p(building_.points[3 * i], building_.points[3 * i + 1], building_.points[3 * i + 2]);
    if (building_.line_kind[static_cast<std::size_t>(line)] == static_cast<uint8_t>(protocol::ChunkKind::kReturns)) {
      xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
      scan.line.push_back(line);
      continue;
    }
    if (!free_beams) continue;  // the ends of beams that met nothing are no obstacle
    const Eigen::Vector3d d = p.cast<double>() - building_.origins_W[static_cast<std::size_t>(line)];
    const double range = d.norm();
    if (!(range > 0)) continue;
    scan.no_return_dir_W.push_back((d / range).cast<float>());
    scan.no_return_line.push_back(line);
    scan.no_return_range_m.push_back(static_cast<float>(range));
  }
  scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  scan.origins_W = building_.origins_W;
  scan.encoder_angle.assign(scan.origins_W.size(), 0.0);
  scan.rays = scan.points.size() + scan.no_return_dir_W.size();
  return scan;
}

void CollisionService::MergeIntoLiveMap(KinematicsData* kinematics) {
  const auto t0 = std::chrono::steady_clock::now();
  // Without the crane's pose its own returns would be taken for obstacles and, at the first
  // update, free space declared around a crane that is not there.
  if (!building_.q_known)
    throw LoadError("environment update", "no joint state had arrived: the crane's own returns cannot be filtered out (send joints first)");
  if (ComputeForwardKinematics(*model_, building_.q, kinematics) != KinematicsStatus::kOk)
    throw LoadError("environment update", "the crane's joints at the update could not be posed, so its own returns cannot be filtered");
  live_map_->PoseCrane(kinematics->X_WL);
  // The site's start check: the crane stood in clear space when the first scan arrived (its
  // links' insides are never observed, nor the space they shade right around them).
  if (live_scans_ == 0) live_map_->DeclareFreeAroundCrane(watched_links_, config_.scenario.perception.start_free);
  const Scan filtered = live_map_->SelfFilter(BuiltScan(true));
  const double captured = std::isfinite(building_.captured_at) ? building_.captured_at : building_.completed_at;
  const ObservedSpaceUpdate u = live_map_->Merge(filtered, captured - start_time_);
  const EnvironmentModel& e = live_map_->environment();
  if (e.cloud.size() > config_.max_environment_points)
    throw LoadError("environment update", "the live map would give " + std::to_string(e.cloud.size()) +
                                              " environment points, more than server.max_environment_points (" +
                                              std::to_string(config_.max_environment_points) + "): coarsen perception.resolution or raise the limit");
  ++live_scans_;
  std::unique_ptr<WorldSet> set;
  auto environment = std::make_shared<const EnvironmentModel>(e);
  if (spare_) {
    set = std::move(spare_);
    const ObjectGeometry geometry = EnvironmentGeometry(*environment);
    set->world->ReplaceEnvironment(geometry);
    set->world->SetMappedVolume(environment->mapped_volume_W);
    if (set->monitor) {
      set->monitor->ReplaceEnvironment(geometry);
      set->monitor->SetMappedVolume(environment->mapped_volume_W);
    }
    set->environment = std::move(environment);
  } else {
    set = BuildWorldSet(std::move(environment));
  }
  set->version = next_version_++;
  set->data_time = captured;
  set->scans = live_scans_;
  set->observed = live_map_->space().Observations();
  if (people_template_) {
    set->people = std::make_unique<PeopleSeparation>(*people_template_);
    set->people->SetFromMap(live_map_->space(), config_.scenario.people);
  }
  const std::size_t arrived = set->people ? set->people->arrived() : 0;
  delete built_.exchange(set.release(), std::memory_order_acq_rel);  // an unadopted older one is dropped
  environment_updates_.fetch_add(1);
  LogNow("environment update %u (live map, %zu beams, %zu cells changed) merged in %.3f s: %zu occupied and %zu unobserved-frontier points, %zu arrived cells",
         building_.update_id, u.beams, u.changed, SecondsSince(t0), live_map_->occupied_points(), e.cloud.size() - live_map_->occupied_points(), arrived);
}

}  // namespace craneguard
