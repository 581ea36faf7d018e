// The collision server's core, fed datagrams directly: its reports equal the in-process world,
// each safety condition raises its flag, bad input is counted and logged and does not disturb
// the answers, the monitor catches a corrupted backend within one period, and a scan sent in
// chunks is merged while queries go on.

#include "craneguard/server/collision_service.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/scene.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/message_auth.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using protocol::Counter;
using protocol::MessageType;

// A backend that is another one (`inner`, brute force unless set) plus a fixed error on every
// distance within the margin, or (`miss: 1`) that reports every such pair beyond its margin: the
// "corrupted channel" the monitor must catch.
class OffsetBackend : public DistanceBackend {
 public:
  std::string name() const override { return "offset_test"; }
  void Configure(const BackendConfig& config) override {
    offset_ = config.GetDouble("offset", 0.01);
    miss_ = config.GetInt("miss", 0) != 0;
    BackendConfig inner = config;
    inner.backend = config.GetString("inner", "brute");
    inner.options.clear();
    inner_ = CreateBackend(inner);
  }
  ObjectId AddObject(const ObjectGeometry& o) override { return inner_->AddObject(o); }
  void UpdateObject(ObjectId id, const ObjectGeometry& o) override { inner_->UpdateObject(id, o); }
  PairId AddPair(ObjectId a, ObjectId b) override {
    ++pairs_;
    return inner_->AddPair(a, b);
  }

 protected:
  void DoComputeDistance(PairId pair, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    inner_->ComputeDistance(pair, X_WA, X_WB, margin, result);
    if (!result->within_margin()) return;
    if (miss_) *result = PairResult{};
    else result->distance += offset_;
  }
  int32_t num_pairs() const override { return pairs_; }

 private:
  std::unique_ptr<DistanceBackend> inner_;
  double offset_ = 0.01;
  bool miss_ = false;
  int32_t pairs_ = 0;
};

// The shipped config, with a deadline a loaded machine (or a sanitizer) cannot miss: the tests
// that are about the deadline set their own.
ServerConfig PaperConfig() {
  ServerConfig c = ServerConfig::Load(test::SourcePath("configs/paper_server.yaml"));
  c.limits.query_deadline = 1.0;
  return c;
}

// The shipped config's clients: crane (joint_sensor, controller), scanner, operator (controller).
const ClientKey& CraneKey(const ServerConfig& c) { return c.clients.at(0).key; }
const ClientKey& ScannerKey(const ServerConfig& c) { return c.clients.at(1).key; }
const ClientKey& OperatorKey(const ServerConfig& c) { return c.clients.at(2).key; }

// A key of the given id whose bytes are a fixed pattern (tests only).
ClientKey TestKey(uint32_t id, uint8_t seed) {
  std::array<uint8_t, kKeySize> k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<uint8_t>(seed + 7 * i);
  return MakeClientKey(id, k.data(), k.size());
}

// Adds a client to the config (another key, so its sequence numbering is its own).
const ClientKey& AddClient(ServerConfig* c, const std::string& name, uint32_t id, uint32_t roles) {
  c->clients.push_back({name, roles, TestKey(id, static_cast<uint8_t>(id))});
  return c->clients.back().key;
}

// q = 0: the grabber hangs over the obstacle's corner, many pairs within their margins.
Eigen::VectorXd NearObstacle() { return Eigen::VectorXd::Zero(6); }
// The paper scenario's start: nothing within the margins.
Eigen::VectorXd AtStart() {
  Eigen::VectorXd q(6);
  q << 0.631079388, 0.675092454, -1.35091948, 0.098166979, -0.675827029, 0;
  return q;
}

// Collects the service's log lines (written from its builder thread, or by FlushLog).
struct Lines {
  std::mutex mutex;
  std::vector<std::string> lines;
  static void Sink(void* self, const char* line) {
    auto* l = static_cast<Lines*>(self);
    std::lock_guard<std::mutex> lock(l->mutex);
    l->lines.emplace_back(line);
  }
  bool Contains(CollisionService& service, const std::string& s) {
    service.FlushLog();
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& l : lines)
      if (l.find(s) != std::string::npos) return true;
    return false;
  }
  std::size_t Count(CollisionService& service) {
    service.FlushLog();
    std::lock_guard<std::mutex> lock(mutex);
    return lines.size();
  }
};

// A client of a service: its key, session and numbering. Its first datagram is answered with a
// session challenge, which it adopts (as ServerClient does) before sending what was asked.
class Sender {
 public:
  Sender(CollisionService* s, const ClientKey& key, uint64_t id = 0x7f000001ull << 16 | 5000, uint32_t session = 0x1234)
      : service_(s), key_(key), id_(id), session_(session) {}

  std::size_t Joints(const Eigen::VectorXd& q, double now, double sample_age = 0) {
    Handshake(now);
    protocol::JointState m;
    m.send_time_ns = 42;
    m.sample_age = sample_age;
    m.num_positions = static_cast<uint16_t>(q.size());
    for (Eigen::Index i = 0; i < q.size(); ++i) m.q[static_cast<std::size_t>(i)] = q[i];
    const std::size_t n = protocol::EncodeJointState(Next(MessageType::kJointState), m, out_.data(), out_.size());
    return Deliver(n, now);
  }
  std::size_t Request(MessageType type, double now) {
    Handshake(now);
    const std::size_t n = protocol::EncodeTimeRequest(Next(type), {7}, out_.data(), out_.size());
    return Deliver(n, now);
  }
  std::size_t Raw(const std::vector<uint8_t>& bytes, double now) {
    std::copy(bytes.begin(), bytes.end(), out_.begin());
    return Deliver(bytes.size(), now, false);
  }
  /// Seals (unless `seal` is false) and hands the datagram to the service.
  std::size_t Deliver(std::size_t n, double now, bool seal = true) {
    if (seal) auth::Seal(key_, out_.data(), n);
    last_sent_.assign(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(n));
    reply_size_ = service_->Handle(out_.data(), n, id_, now, reply_.data(), reply_.size());
    return reply_size_;
  }
  /// Learns the service's session (a status request answered with a challenge), once.
  void Handshake(double now) {
    if (server_session_ != 0) return;
    const std::size_t n = protocol::EncodeTimeRequest(Next(MessageType::kStatusRequest), {1}, out_.data(), out_.size());
    ASSERT_GT(Deliver(n, now), 0u);
    protocol::Header h;
    ASSERT_EQ(protocol::DecodeHeader(reply_.data(), reply_size_, &h), protocol::Reject::kNone);
    ASSERT_EQ(h.type, MessageType::kSessionChallenge);
    ASSERT_TRUE(auth::Verify(key_, reply_.data(), reply_size_));
    protocol::SessionChallenge c;
    ASSERT_EQ(protocol::DecodeSessionChallenge(reply_.data() + protocol::kHeaderSize, h.payload_size, &c), protocol::Reject::kNone);
    server_session_ = h.session;
    sequence_ = std::max(sequence_, c.last_sequence);
  }
  protocol::Header Next(MessageType type) {
    protocol::Header h;
    h.type = type;
    h.session = session_;
    h.sequence = ++sequence_;
    h.key_id = key_.id;
    h.peer_session = server_session_;
    return h;
  }
  protocol::Header ReplyHeader() {
    protocol::Header h;
    EXPECT_EQ(protocol::DecodeHeader(reply_.data(), reply_size_, &h), protocol::Reject::kNone);
    return h;
  }
  const uint8_t* reply() const { return reply_.data(); }
  std::size_t reply_size() const { return reply_size_; }
  const protocol::DistanceReport& Report() {
    protocol::Header h;
    EXPECT_EQ(protocol::DecodeHeader(reply_.data(), reply_size_, &h), protocol::Reject::kNone);
    EXPECT_EQ(h.type, MessageType::kDistanceReport);
    EXPECT_EQ(protocol::DecodeDistanceReport(reply_.data() + protocol::kHeaderSize, h.payload_size, report_.get()),
              protocol::Reject::kNone);
    return *report_;
  }
  const protocol::StatusReply& Status() {
    protocol::Header h;
    EXPECT_EQ(protocol::DecodeHeader(reply_.data(), reply_size_, &h), protocol::Reject::kNone);
    EXPECT_EQ(protocol::DecodeStatusReply(reply_.data() + protocol::kHeaderSize, h.payload_size, status_.get()),
              protocol::Reject::kNone);
    return *status_;
  }
  protocol::EnvironmentAck Ack() {
    protocol::Header h;
    protocol::EnvironmentAck a;
    EXPECT_EQ(protocol::DecodeHeader(reply_.data(), reply_size_, &h), protocol::Reject::kNone);
    EXPECT_EQ(protocol::DecodeEnvironmentAck(reply_.data() + protocol::kHeaderSize, h.payload_size, &a), protocol::Reject::kNone);
    return a;
  }
  std::vector<uint8_t> last_sent_;
  std::vector<uint8_t> out_ = std::vector<uint8_t>(protocol::kMaxDatagram);

 private:
  CollisionService* service_;
  ClientKey key_;
  uint64_t id_;
  uint32_t session_;
  uint32_t server_session_ = 0;
  uint64_t sequence_ = 0;
  std::vector<uint8_t> reply_ = std::vector<uint8_t>(protocol::kMaxDatagram);
  std::size_t reply_size_ = 0;
  std::unique_ptr<protocol::DistanceReport> report_ = std::make_unique<protocol::DistanceReport>();
  std::unique_ptr<protocol::StatusReply> status_ = std::make_unique<protocol::StatusReply>();
};

TEST(CollisionService, ReportsEqualTheInProcessWorldBitForBit) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  CollisionService service(config);
  // The same scenario built in process.
  const Scene scene = LoadScene(config.scenario.scene);
  const EnvironmentModel env = BuildScenarioEnvironment(config.scenario, scene);
  CollisionWorld world(service.model(), config.scenario.collision, EnvironmentGeometry(env), CreateBackend(config.scenario.distance));
  world.SetMappedVolume(env.mapped_volume_W);
  Sender sender(&service, CraneKey(config));
  const double now = SteadySeconds();
  int within = 0;
  for (const Eigen::VectorXd& q : {NearObstacle(), AtStart()}) {
    ASSERT_GT(sender.Joints(q, now), 0u);
    const auto& report = sender.Report();
    world.Update(q);
    ASSERT_EQ(report.num_pairs, world.pairs().size());
    EXPECT_EQ(report.flags, 0u);
    EXPECT_EQ(report.environment_version, 1u);
    for (std::size_t i = 0; i < world.pairs().size(); ++i) {
      const PairResult& r = world.results()[i];
      const auto& rec = report.pairs[i];
      EXPECT_EQ(rec.status, static_cast<uint8_t>(r.status)) << world.pairs()[i].name;
      EXPECT_EQ(rec.distance, r.distance) << world.pairs()[i].name;
      EXPECT_EQ(rec.clearance_lower_bound, r.clearance_lower_bound_m) << world.pairs()[i].name;
      EXPECT_EQ(rec.clearance_terms, r.clearance_terms) << world.pairs()[i].name;
      EXPECT_NE(rec.clearance_terms & kTermCoveringA, 0u) << world.pairs()[i].name;
      if (r.within_margin()) {
        ++within;
        for (int k = 0; k < 3; ++k) {
          EXPECT_EQ(rec.p_WCa[static_cast<std::size_t>(k)], r.p_WCa[k]);
          EXPECT_EQ(rec.p_WCb[static_cast<std::size_t>(k)], r.p_WCb[k]);
          EXPECT_EQ(rec.nhat_BA_W[static_cast<std::size_t>(k)], r.nhat_BA_W[k]);
        }
      }
    }
  }
  EXPECT_GT(within, 2) << "the near pose must put pairs within their margins";
}

// clearance_low comes from the certified lower bound, not the point distance: a limit between
// the two raises it although every point distance is above the limit.
TEST(CollisionService, ClearanceLowUsesTheCertifiedLowerBound) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  const Scene scene = LoadScene(config.scenario.scene);
  const EnvironmentModel env = BuildScenarioEnvironment(config.scenario, scene);
  const RobotModel model = LoadUrdf(config.scenario.model);
  CollisionWorld world(model, config.scenario.collision, EnvironmentGeometry(env), CreateBackend(config.scenario.distance));
  world.SetMappedVolume(env.mapped_volume_W);
  world.Update(NearObstacle());
  const double near_bound = world.MinClearanceLowerBound(), near_distance = world.MinDistance();
  world.Update(AtStart());
  const double start_bound = world.MinClearanceLowerBound();
  ASSERT_LT(near_bound, near_distance);
  config.limits.min_clearance = 0.5 * (near_bound + near_distance);
  config.limits.query_deadline = 10.0;  // s: only the clearance flag is under test, even under ASan on a loaded machine
  ASSERT_LT(config.limits.min_clearance, start_bound);
  CollisionService service(config);
  Sender sender(&service, CraneKey(config));
  const double now = SteadySeconds();
  ASSERT_GT(sender.Joints(NearObstacle(), now), 0u);
  EXPECT_EQ(sender.Report().flags, uint32_t{protocol::kClearanceLow});
  ASSERT_GT(sender.Joints(AtStart(), now + 0.001), 0u);
  EXPECT_EQ(sender.Report().flags, 0u);
}

TEST(CollisionService, StaleJointsStaleEnvironmentAndNoJointsAreFlagged) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.joint_max_age = 0.05;
  // s: the environment is dated when it was built, inside the constructor; the rest of building
  // the service took 40 s under TSan on a loaded machine. 600 s is twice the test's CTest timeout,
  // so no build can use it up while the test runs.
  config.limits.environment_max_age = 600.0;
  CollisionService service(config);
  Sender sensor(&service, CraneKey(config)), controller(&service, OperatorKey(config), 0x7f000001ull << 16 | 6000, 0x999);
  const double t0 = SteadySeconds();

  ASSERT_GT(controller.Request(MessageType::kReportRequest, t0), 0u);
  EXPECT_EQ(controller.Report().flags, uint32_t{protocol::kNoJoints});
  EXPECT_EQ(controller.Report().num_pairs, 0);

  ASSERT_GT(sensor.Joints(AtStart(), t0), 0u);
  EXPECT_EQ(sensor.Report().flags, 0u);
  // Readings that were already old when sent.
  ASSERT_GT(sensor.Joints(AtStart(), t0, 0.08), 0u);
  EXPECT_EQ(sensor.Report().flags, uint32_t{protocol::kStaleJoints});
  ASSERT_GT(sensor.Joints(AtStart(), t0 + 0.01, 0.0), 0u);
  EXPECT_EQ(sensor.Report().flags, 0u);

  // The sensor stops: 30 ms later the data is fresh enough, 100 ms later it is stale.
  ASSERT_GT(controller.Request(MessageType::kReportRequest, t0 + 0.04), 0u);
  EXPECT_EQ(controller.Report().flags, 0u);
  EXPECT_NEAR(controller.Report().joint_age, 0.03, 1e-9);
  ASSERT_GT(controller.Request(MessageType::kReportRequest, t0 + 0.11), 0u);
  EXPECT_EQ(controller.Report().flags, uint32_t{protocol::kStaleJoints});
  EXPECT_EQ(controller.Report().num_pairs, 26) << "a stale report still carries the distances";
  ASSERT_GT(controller.Request(MessageType::kStatusRequest, t0 + 0.11), 0u);
  EXPECT_EQ(controller.Status().flags, uint32_t{protocol::kStaleJoints});

  // The environment (built at start) grows older than its 600 s limit.
  ASSERT_GT(sensor.Joints(AtStart(), t0 + 610.0), 0u);
  EXPECT_EQ(sensor.Report().flags, uint32_t{protocol::kStaleEnvironment});
  EXPECT_GT(sensor.Report().environment_age, 610.0);
}

TEST(CollisionService, InvalidJointVectorsAreAnsweredWithTheReason) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  Lines log;  // outlives the service, which flushes its last lines on destruction
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender sender(&service, CraneKey(config));
  const double now = SteadySeconds();
  Eigen::VectorXd q = AtStart();
  q[2] = std::nan("");
  ASSERT_GT(sender.Joints(q, now), 0u);
  EXPECT_TRUE(sender.Report().flags & protocol::kInvalidJoints);
  EXPECT_EQ(sender.Report().num_pairs, 0);
  ASSERT_GT(sender.Joints(Eigen::VectorXd::Zero(4), now), 0u);  // the model has 6
  EXPECT_TRUE(sender.Report().flags & protocol::kInvalidJoints);
  EXPECT_EQ(service.counter(Counter::kInvalidJoints), 2u);
  EXPECT_TRUE(log.Contains(service, "4 positions (the model has 6)"));
  ASSERT_GT(sender.Joints(AtStart(), now), 0u);
  EXPECT_EQ(sender.Report().flags, 0u);
}

TEST(CollisionService, AQuerySlowerThanTheDeadlineIsFlagged) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.query_deadline = 1e-7;  // no real query is this fast
  Lines log;  // outlives the service, which flushes its last lines on destruction
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender sender(&service, CraneKey(config));
  ASSERT_GT(sender.Joints(NearObstacle(), SteadySeconds()), 0u);
  EXPECT_EQ(sender.Report().flags, uint32_t{protocol::kDeadlineMissed});
  EXPECT_GT(sender.Report().query_time, 1e-7);
  EXPECT_EQ(service.counter(Counter::kDeadlineMisses), 1u);
  EXPECT_TRUE(log.Contains(service, "over the 0.000 ms deadline"));
}

TEST(CollisionService, BadDatagramsAreCountedLoggedAndDoNotDisturbTheAnswers) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.log_first = 3;
  config.log_every = 100;
  const ClientKey other = AddClient(&config, "other", 77, kRoleJointSensor);
  Lines log;  // outlives the service, which flushes its last lines on destruction
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender good(&service, CraneKey(config)), attacker(&service, other, 0x0a000002ull << 16 | 666, 0x77);
  const double now = SteadySeconds();
  ASSERT_GT(good.Joints(NearObstacle(), now), 0u);
  const double reference = good.Report().pairs[0].distance;

  ASSERT_GT(attacker.Joints(AtStart(), now), 0u);
  const std::vector<uint8_t> valid = attacker.last_sent_;
  std::vector<std::vector<uint8_t>> bad;
  bad.push_back({});                                          // empty
  bad.push_back(std::vector<uint8_t>(valid.begin(), valid.begin() + 20));  // truncated header
  bad.push_back(std::vector<uint8_t>(valid.begin(), valid.end() - 8));     // truncated payload
  auto trailing = valid;
  trailing.push_back(1);
  bad.push_back(trailing);                                    // oversized
  auto flipped = valid;
  flipped[40] ^= 0x10;
  bad.push_back(flipped);                                     // checksum
  auto magic = valid;
  magic[1] = 'X';
  bad.push_back(magic);
  for (const auto& b : bad) EXPECT_EQ(attacker.Raw(b, now), 0u);
  // Replayed (the same sequence again): not acted on, answered with a challenge.
  EXPECT_GT(attacker.Raw(valid, now), 0u);
  EXPECT_EQ(attacker.ReplyHeader().type, MessageType::kSessionChallenge);
  // A server-to-client type sent to the server.
  protocol::EnvironmentAck ack;
  const std::size_t n = protocol::EncodeEnvironmentAck(attacker.Next(MessageType::kEnvironmentAck), ack, attacker.out_.data(),
                                                       attacker.out_.size());
  EXPECT_EQ(attacker.Deliver(n, now), 0u);
  // The previous version (2: MAC trailer, 88-byte pair records), correctly checksummed.
  auto version = valid;
  version[4] = 2;
  const uint32_t crc = protocol::DatagramChecksum(version.data(), version.size() - protocol::kMacSize);
  for (int i = 0; i < 4; ++i) version[12 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(crc >> (8 * i));
  EXPECT_EQ(attacker.Raw(version, now), 0u);

  using protocol::Reject;
  EXPECT_EQ(service.rejected(Reject::kTruncated), 3u);
  EXPECT_EQ(service.rejected(Reject::kOversized), 1u);
  EXPECT_EQ(service.rejected(Reject::kBadChecksum), 1u);
  EXPECT_EQ(service.rejected(Reject::kBadMagic), 1u);
  EXPECT_EQ(service.rejected(Reject::kReplayed), 1u);
  EXPECT_EQ(service.rejected(Reject::kUnknownType), 1u);
  EXPECT_EQ(service.rejected(Reject::kBadVersion), 1u);
  EXPECT_EQ(service.counter(Counter::kRejected), 11u);  // and the two first contacts, challenged
  EXPECT_EQ(service.rejected(Reject::kStaleSession), 2u);
  EXPECT_TRUE(log.Contains(service, "from 10.0.0.2:666: replayed: client 'other': sequence 2 after 2"));
  EXPECT_TRUE(log.Contains(service, "bad_checksum"));
  EXPECT_TRUE(log.Contains(service, "bytes of protocol version 2, this server speaks version 4"));

  // A flood: logged only for the first 3 and every 100th of a reason.
  const std::size_t lines_before = log.Count(service);
  for (int i = 0; i < 1000; ++i) attacker.Raw(flipped, now);
  EXPECT_EQ(service.rejected(Reject::kBadChecksum), 1001u);
  EXPECT_LE(log.Count(service) - lines_before, 12u);

  ASSERT_GT(good.Joints(NearObstacle(), now), 0u);
  EXPECT_EQ(good.Report().flags, 0u);
  EXPECT_EQ(good.Report().pairs[0].distance, reference);
  // A client that restarts (a new session, the server's session unknown) is challenged once and
  // then numbers its datagrams above everything accepted under its key: a restart, not a replay.
  Sender restarted(&service, other, 0x0a000002ull << 16 | 667, 0x78);
  EXPECT_GT(restarted.Joints(AtStart(), now), 0u);
  EXPECT_EQ(restarted.ReplyHeader().type, MessageType::kDistanceReport);
}

// A request whose own session is 0 (the protocol has every sender choose a nonzero one) is not
// served, not even challenged: counted and logged as bad_payload.
TEST(CollisionService, ARequestWhoseSessionIsZeroIsNotServed) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  Lines log;
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender zero(&service, CraneKey(config), 0x7f000001ull << 16 | 5001, 0);
  const double now = SteadySeconds();
  const std::size_t n = protocol::EncodeTimeRequest(zero.Next(MessageType::kStatusRequest), {1}, zero.out_.data(), zero.out_.size());
  EXPECT_EQ(zero.Deliver(n, now), 0u);
  EXPECT_EQ(service.rejected(protocol::Reject::kBadPayload), 1u);
  EXPECT_EQ(service.rejected(protocol::Reject::kStaleSession), 0u) << "not challenged either";
  EXPECT_TRUE(log.Contains(service, "sent session 0"));
  // The same client with a session of its own is served.
  Sender good(&service, CraneKey(config), 0x7f000001ull << 16 | 5002, 0x4242);
  ASSERT_GT(good.Joints(AtStart(), now), 0u);
  EXPECT_EQ(good.ReplyHeader().type, MessageType::kDistanceReport);
}

TEST(CollisionService, MonitorRaisesDisagreementWithinOnePeriodForACorruptedBackend) {
  BackendRegistry::Global().Register("offset_test", "brute force plus an offset (test double)",
                                     [] { return std::make_unique<OffsetBackend>(); });
  for (const bool corrupted : {false, true}) {
    ServerConfig config = PaperConfig();
    config.monitor.enabled = true;
    config.monitor.every = 13;
    config.monitor.bound = 1e-6;
    config.monitor.distance.backend = corrupted ? "offset_test" : "brute";
    config.monitor.distance.options = corrupted ? std::map<std::string, std::string>{{"offset", "0.01"}} : std::map<std::string, std::string>{};
    config.limits.query_deadline = 10;  // the corrupted monitor is brute force: slow, not late here
    Lines log;  // outlives the service, which flushes its last lines on destruction
    CollisionService service(config);
    service.set_log(&Lines::Sink, &log);
    Sender sender(&service, CraneKey(config));
    const double t0 = SteadySeconds();
    int first_flag = -1;
    for (int cycle = 0; cycle < 3 * config.monitor.every; ++cycle) {
      ASSERT_GT(sender.Joints(NearObstacle(), t0 + 0.01 * cycle), 0u);
      if (first_flag < 0 && (sender.Report().flags & protocol::kDisagreement)) first_flag = cycle;
    }
    EXPECT_EQ(service.counter(Counter::kMonitorChecks), 3u * 26u);
    if (corrupted) {
      ASSERT_GE(first_flag, 0) << "no disagreement raised";
      EXPECT_LT(first_flag, config.monitor.every) << "raised later than one monitor period";
      EXPECT_GT(service.counter(Counter::kDisagreements), 0u);
      EXPECT_TRUE(log.Contains(service, "disagreement on "));
      // The pairs it disagrees on are marked in the report.
      int marked = 0;
      for (int i = 0; i < sender.Report().num_pairs; ++i) marked += sender.Report().pairs[static_cast<std::size_t>(i)].flags & 1;
      EXPECT_GT(marked, 0);
    } else {
      EXPECT_EQ(first_flag, -1) << "two exact backends must agree";
      EXPECT_EQ(service.counter(Counter::kDisagreements), 0u);
    }
  }
}

// The shipped monitor, a second exact method, against a primary that answers wrong: every
// distance within the margin 1 mm long, or every such pair reported beyond its margin. Each is
// flagged within one monitor period; the true primary (dualtree) is never flagged, near the
// obstacle where most pairs are within their margins.
TEST(CollisionService, TheShippedMonitorFlagsAPrimaryThatAnswersWrong) {
  BackendRegistry::Global().Register("offset_test", "another backend plus an offset (test double)",
                                     [] { return std::make_unique<OffsetBackend>(); });
  for (const std::string corruption : {"", "offset", "miss"}) {
    SCOPED_TRACE("corruption '" + corruption + "'");
    ServerConfig config = PaperConfig();
    ASSERT_TRUE(config.monitor.enabled);
    ASSERT_EQ(config.monitor.distance.backend, "nanoflann_exact");
    ASSERT_EQ(config.scenario.distance.backend, "dualtree");
    if (!corruption.empty()) {
      config.scenario.distance.backend = "offset_test";
      config.scenario.distance.options = {{"inner", "dualtree"}, {"offset", "0.001"}, {"miss", corruption == "miss" ? "1" : "0"}};
    }
    Lines log;  // outlives the service, which flushes its last lines on destruction
    CollisionService service(config);
    service.set_log(&Lines::Sink, &log);
    Sender sender(&service, CraneKey(config));
    const double t0 = SteadySeconds();
    int first_flag = -1, within = 0;
    for (int cycle = 0; cycle < 2 * config.monitor.every; ++cycle) {
      ASSERT_GT(sender.Joints(NearObstacle(), t0 + 0.01 * cycle), 0u);
      if (first_flag < 0 && (sender.Report().flags & protocol::kDisagreement)) first_flag = cycle;
      if (cycle == 0)
        for (const auto& r : service.world().results()) within += r.within_margin();
    }
    EXPECT_EQ(service.counter(Counter::kMonitorChecks), 2u * 26u);
    if (corruption.empty()) {
      EXPECT_GT(within, 3) << "the pose must put pairs within their margins";
      EXPECT_EQ(first_flag, -1) << "two exact backends must agree";
      EXPECT_EQ(service.counter(Counter::kDisagreements), 0u);
    } else {
      ASSERT_GE(first_flag, 0) << "no disagreement raised";
      EXPECT_LT(first_flag, config.monitor.every) << "raised later than one monitor period";
      EXPECT_TRUE(log.Contains(service, "monitor nanoflann_exact says"));
    }
  }
}

TEST(CollisionService, ScanChunksAreMergedWhileQueriesContinue) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  Lines log;  // outlives the service, which flushes its last lines on destruction
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender sender(&service, CraneKey(config));
  double now = SteadySeconds();
  // At the first goal of the paper scenario the grabber hangs ~0.22 m over the floor.
  Eigen::VectorXd q(6);
  q << -0.0790246298, 0.433250646, -0.756387629, 0.745205562, -0.323081536, -0.00249611124;
  ASSERT_GT(sender.Joints(q, now), 0u);
  const int grabber_pair = 0;
  ASSERT_EQ(service.world().pairs()[grabber_pair].name, "grabber/environment");
  const auto before = sender.Report().pairs[grabber_pair];
  ASSERT_EQ(before.status, static_cast<uint8_t>(DistanceStatus::kWithinMargin));
  const Eigen::Vector3d p_WCa(before.p_WCa[0], before.p_WCa[1], before.p_WCa[2]);
  ASSERT_GT(before.distance, 0.15);

  // A new obstacle appears: a 0.6 × 0.6 m plate 0.08 m under the grabber's nearest point,
  // scanned from the mast.
  const Eigen::Vector3d origin(5.6, 2.6, 2.4);
  const double plate_z = p_WCa.z() - 0.08;
  std::vector<float> points;
  for (double x = -0.3; x <= 0.3; x += 0.02)
    for (double y = -0.3; y <= 0.3; y += 0.02)
      points.insert(points.end(), {float(p_WCa.x() + x), float(p_WCa.y() + y), float(plate_z)});
  const uint32_t n_points = static_cast<uint32_t>(points.size() / 3);
  const uint32_t per_chunk = 200;
  const uint16_t chunks = static_cast<uint16_t>((n_points + per_chunk - 1) / per_chunk);
  Sender scanner(&service, ScannerKey(config), 0x7f000001ull << 16 | 7000, 0x5ca);
  scanner.Handshake(now);
  for (uint16_t c = 0; c < chunks; ++c) {
    protocol::EnvironmentChunk chunk;
    chunk.update_id = 5;
    chunk.chunk_index = c;
    chunk.chunk_count = chunks;
    chunk.mode = protocol::ChunkMode::kMerge;
    chunk.origin_W = {origin.x(), origin.y(), origin.z()};
    chunk.num_points = std::min(per_chunk, n_points - c * per_chunk);
    const std::size_t size = protocol::EncodeEnvironmentChunk(scanner.Next(MessageType::kEnvironmentChunk), chunk,
                                                              points.data() + 3 * c * per_chunk, scanner.out_.data(), scanner.out_.size());
    ASSERT_GT(scanner.Deliver(size, now), 0u);
    EXPECT_EQ(scanner.Ack().state, c + 1 < chunks ? protocol::AckState::kReceiving : protocol::AckState::kQueued);
    EXPECT_EQ(scanner.Ack().chunks_received, c + 1);
  }
  const double completed = now;  // the update's data time: when its last chunk arrived
  // Queries go on while the builder merges; they use version 1 until the new world is adopted.
  // No wall-clock deadline (a sanitized build on a loaded machine took over 60 s): the loop ends
  // at the first query that began with the builder idle, which must see the built world.
  int answered_while_building = 0;
  uint32_t version = 1;
  for (;;) {
    const bool was_building = service.building();
    now = SteadySeconds();
    ASSERT_GT(sender.Joints(q, now), 0u);
    version = sender.Report().environment_version;
    if (version != 1 || !was_building) break;
    ++answered_while_building;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(version, 2u) << "the update was not applied";
  EXPECT_GT(answered_while_building, 0);
  const auto& r = sender.Report().pairs[grabber_pair];
  ASSERT_EQ(r.status, static_cast<uint8_t>(DistanceStatus::kWithinMargin));
  EXPECT_NEAR(r.distance, 0.08, 0.03) << "the grabber must see the new plate";
  EXPECT_NEAR(r.p_WCb[2], plate_z, 1e-4);
  EXPECT_NEAR(sender.Report().environment_age, now - completed, 1e-9) << "dated when its last chunk arrived";
  EXPECT_TRUE(log.Contains(service, "environment update 5 (merge"));
  ASSERT_GT(sender.Request(MessageType::kStatusRequest, now), 0u);
  EXPECT_EQ(sender.Status().counters[static_cast<std::size_t>(Counter::kEnvironmentUpdates)], 1u);
  EXPECT_EQ(sender.Status().environment_version, 2u);
}

}  // namespace
}  // namespace craneguard

namespace craneguard {
namespace {

// A joint state under `key` (key id, MAC) with the given numbering, as a forger would build it.
std::vector<uint8_t> SealedJoints(const ClientKey& key, uint32_t key_id, const Eigen::VectorXd& q, uint64_t sequence,
                                  uint32_t server_session) {
  protocol::Header h;
  h.type = MessageType::kJointState;
  h.session = 0x666;
  h.sequence = sequence;
  h.key_id = key_id;
  h.peer_session = server_session;
  protocol::JointState m;
  m.num_positions = static_cast<uint16_t>(q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) m.q[static_cast<std::size_t>(i)] = q[i];
  std::vector<uint8_t> out(protocol::kMaxDatagram);
  const std::size_t n = protocol::EncodeJointState(h, m, out.data(), out.size());
  auth::Seal(key, out.data(), n);
  out.resize(n);
  return out;
}

TEST(CollisionService, ForgedModifiedReplayedAndWrongRoleDatagramsAreCountedAndDropped) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  CollisionService service(config);
  using protocol::Reject;
  Sender crane(&service, CraneKey(config));
  const double now = SteadySeconds();
  ASSERT_GT(crane.Joints(AtStart(), now), 0u);
  ASSERT_EQ(crane.Report().flags, 0u);
  const auto reference = crane.Report();
  const std::vector<uint8_t> genuine = crane.last_sent_;
  const uint32_t server_session = crane.ReplyHeader().session;
  // The reply is MACed under the crane's key, and under no other.
  EXPECT_TRUE(auth::Verify(CraneKey(config), crane.reply(), crane.reply_size()));
  EXPECT_FALSE(auth::Verify(ScannerKey(config), crane.reply(), crane.reply_size()));

  // Each would put the grabber over the obstacle if the server took it; none gets an answer.
  const uint64_t attacker = 0x7f000001ull << 16 | 31337;
  std::vector<uint8_t> reply(protocol::kMaxDatagram);
  auto deliver = [&](const std::vector<uint8_t>& d) { return service.Handle(d.data(), d.size(), attacker, now, reply.data(), reply.size()); };
  // Forged: the crane's key id and the right session, but not the crane's key.
  EXPECT_EQ(deliver(SealedJoints(TestKey(CraneKey(config).id, 99), CraneKey(config).id, NearObstacle(), 1000, server_session)), 0u);
  EXPECT_EQ(service.rejected(Reject::kBadMac), 1u);
  // A key id nobody has.
  EXPECT_EQ(deliver(SealedJoints(TestKey(4242, 1), 4242, NearObstacle(), 1000, server_session)), 0u);
  EXPECT_EQ(service.rejected(Reject::kUnknownKey), 1u);
  // Modified: the genuine datagram with another q[0], the CRC made to match again.
  auto modified = genuine;
  modified[protocol::kHeaderSize + 24 + 7] ^= 0x01;
  const uint32_t crc = protocol::DatagramChecksum(modified.data(), modified.size() - protocol::kMacSize);
  for (int i = 0; i < 4; ++i) modified[12 + static_cast<std::size_t>(i)] = static_cast<uint8_t>(crc >> (8 * i));
  EXPECT_EQ(deliver(modified), 0u);
  EXPECT_EQ(service.rejected(Reject::kBadMac), 2u);
  // Replayed, from another address and port: not acted on, answered (there) with a challenge.
  const std::size_t challenge = deliver(genuine);
  ASSERT_GT(challenge, 0u);
  protocol::Header ch;
  ASSERT_EQ(protocol::DecodeHeader(reply.data(), challenge, &ch), Reject::kNone);
  EXPECT_EQ(ch.type, MessageType::kSessionChallenge);
  EXPECT_EQ(service.rejected(Reject::kReplayed), 1u);
  // Wrong roles: the scanner and the operator may not send joint states, the crane no scans.
  Sender scanner(&service, ScannerKey(config), attacker, 0x51), op(&service, OperatorKey(config), attacker + 1, 0x52);
  EXPECT_EQ(scanner.Joints(NearObstacle(), now), 0u);
  EXPECT_EQ(op.Joints(NearObstacle(), now), 0u);
  protocol::EnvironmentChunk chunk;
  chunk.chunk_count = 1;
  chunk.num_points = 1;
  const float point[3] = {3.f, 0.f, 1.f};
  EXPECT_EQ(crane.Deliver(protocol::EncodeEnvironmentChunk(crane.Next(MessageType::kEnvironmentChunk), chunk, point, crane.out_.data(),
                                                           crane.out_.size()),
                          now),
            0u);
  EXPECT_EQ(service.rejected(Reject::kWrongRole), 3u);
  EXPECT_EQ(service.counter(Counter::kJointStates), 1u) << "only the genuine joint state was taken";
  EXPECT_EQ(service.counter(Counter::kEnvironmentChunks), 0u);

  // The operator (a controller) asks for a report: the crane's joint state, untouched.
  ASSERT_GT(op.Request(MessageType::kReportRequest, now), 0u);
  const auto& r = op.Report();
  EXPECT_EQ(r.flags, 0u);
  EXPECT_EQ(r.joint_sequence, reference.joint_sequence);
  ASSERT_EQ(r.num_pairs, reference.num_pairs);
  for (int i = 0; i < r.num_pairs; ++i) EXPECT_EQ(r.pairs[static_cast<std::size_t>(i)].distance, reference.pairs[static_cast<std::size_t>(i)].distance);
  EXPECT_TRUE(auth::Verify(OperatorKey(config), op.reply(), op.reply_size()));
}

TEST(CollisionService, ADatagramRecordedBeforeARestartIsChallengedAndNotActedOn) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  std::vector<uint8_t> recorded;
  {
    CollisionService first(config);
    Sender crane(&first, CraneKey(config));
    ASSERT_GT(crane.Joints(NearObstacle(), SteadySeconds()), 0u);
    recorded = crane.last_sent_;
  }
  CollisionService second(config);
  std::vector<uint8_t> reply(protocol::kMaxDatagram);
  const double now = SteadySeconds();
  const std::size_t n = second.Handle(recorded.data(), recorded.size(), 99, now, reply.data(), reply.size());
  ASSERT_GT(n, 0u);
  protocol::Header h;
  ASSERT_EQ(protocol::DecodeHeader(reply.data(), n, &h), protocol::Reject::kNone);
  EXPECT_EQ(h.type, MessageType::kSessionChallenge);
  EXPECT_LT(n, recorded.size()) << "a challenge must not amplify";
  EXPECT_EQ(second.rejected(protocol::Reject::kStaleSession), 1u);
  EXPECT_EQ(second.counter(Counter::kJointStates), 0u);
  Sender op(&second, OperatorKey(config));
  ASSERT_GT(op.Request(MessageType::kReportRequest, now), 0u);
  EXPECT_EQ(op.Report().flags, uint32_t{protocol::kNoJoints}) << "the recorded joint state was used";
}

TEST(CollisionService, JointStatesOutsideTheModelsLimitsMeanStop) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.joint_limit_tolerance = 0.01;
  Lines log;
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender crane(&service, CraneKey(config));
  const double now = SteadySeconds();
  const Eigen::VectorXd upper = service.model().upper_limits();
  for (const auto& [joint, value] : std::vector<std::pair<int, double>>{{3, 100.0}, {0, 1e6}, {1, -2.0}, {3, upper[3] + 0.011}}) {
    Eigen::VectorXd q = AtStart();
    q[joint] = value;
    ASSERT_GT(crane.Joints(q, now), 0u);
    EXPECT_EQ(crane.Report().flags & protocol::kInvalidJoints, uint32_t{protocol::kInvalidJoints}) << "q[" << joint << "] = " << value;
    EXPECT_EQ(crane.Report().num_pairs, 0);
  }
  EXPECT_TRUE(log.Contains(service, "q[3] = 100 is outside"));
  // Within the tolerance of a limit: a sensor's rounding, answered.
  Eigen::VectorXd q = AtStart();
  q[3] = upper[3] + 0.009;
  ASSERT_GT(crane.Joints(q, now), 0u);
  EXPECT_EQ(crane.Report().flags & protocol::kInvalidJoints, 0u);
  EXPECT_EQ(crane.Report().num_pairs, 26);
}

TEST(CollisionService, AnUpdateThatWouldGrowTheEnvironmentPastItsBoundIsRejected) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  const std::size_t initial = BuildScenarioEnvironment(config.scenario, LoadScene(config.scenario.scene)).cloud.size();
  config.max_environment_points = initial + 50;
  Lines log;
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender scanner(&service, ScannerKey(config));
  const double now = SteadySeconds();
  scanner.Handshake(now);
  // A 0.6 m square plate in the working area, 2 cm apart: hundreds of new points after thinning.
  std::vector<float> points;
  for (int i = 0; i <= 30; ++i)
    for (int j = 0; j <= 30; ++j) points.insert(points.end(), {3.0f + 0.02f * i, -0.3f + 0.02f * j, 0.5f});
  protocol::EnvironmentChunk chunk;
  chunk.update_id = 9;
  chunk.chunk_count = 1;
  chunk.origin_W = {5.6, 2.6, 2.4};
  chunk.num_points = static_cast<uint32_t>(points.size() / 3);
  ASSERT_GT(scanner.Deliver(protocol::EncodeEnvironmentChunk(scanner.Next(MessageType::kEnvironmentChunk), chunk, points.data(),
                                                             scanner.out_.data(), scanner.out_.size()),
                            now),
            0u);
  ASSERT_EQ(scanner.Ack().state, protocol::AckState::kQueued);
  while (service.building()) std::this_thread::sleep_for(std::chrono::milliseconds(10));  // CTest's timeout bounds it
  EXPECT_TRUE(log.Contains(service, "more than server.max_environment_points (" + std::to_string(initial + 50) + ")"));
  Sender crane(&service, CraneKey(config));
  ASSERT_GT(crane.Joints(AtStart(), SteadySeconds()), 0u);
  EXPECT_EQ(crane.Report().environment_version, 1u) << "the oversized environment was adopted";
}

TEST(CollisionService, UpdatePointsOutsideTheWorkingAreaAreDropped) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  // At the paper scenario's first goal the grabber hangs ~0.22 m over the floor; a plate 0.08 m
  // under its nearest point is seen when inside the working area (ScanChunksAreMerged...). Here
  // the working area ends 0.02 m above that plate, so the same plate must be dropped.
  Eigen::VectorXd q(6);
  q << -0.0790246298, 0.433250646, -0.756387629, 0.745205562, -0.323081536, -0.00249611124;
  double plate_z = 0;
  Eigen::Vector3d p_WCa;
  {
    CollisionService probe(config);
    Sender crane(&probe, CraneKey(config));
    ASSERT_GT(crane.Joints(q, SteadySeconds()), 0u);
    const auto& g = crane.Report().pairs[0];
    ASSERT_EQ(g.status, static_cast<uint8_t>(DistanceStatus::kWithinMargin));
    p_WCa = Eigen::Vector3d(g.p_WCa[0], g.p_WCa[1], g.p_WCa[2]);
    plate_z = p_WCa.z() - 0.08;
  }
  Scene scene = LoadScene(config.scenario.scene);
  scene.processing.working_area.min.z() = plate_z + 0.02;
  CollisionService service(config, &scene);
  service.set_log([](void*, const char*) {}, nullptr);
  Sender crane(&service, CraneKey(config)), scanner(&service, ScannerKey(config), 0x7f000001ull << 16 | 7001, 0x5cb);
  std::vector<float> points;
  for (double x = -0.3; x <= 0.3; x += 0.02)
    for (double y = -0.3; y <= 0.3; y += 0.02) points.insert(points.end(), {float(p_WCa.x() + x), float(p_WCa.y() + y), float(plate_z)});
  protocol::EnvironmentChunk chunk;
  chunk.update_id = 3;
  chunk.chunk_count = 1;
  chunk.origin_W = {5.6, 2.6, 2.4};
  chunk.num_points = static_cast<uint32_t>(points.size() / 3);
  scanner.Handshake(SteadySeconds());
  ASSERT_GT(scanner.Deliver(protocol::EncodeEnvironmentChunk(scanner.Next(MessageType::kEnvironmentChunk), chunk, points.data(),
                                                             scanner.out_.data(), scanner.out_.size()),
                            SteadySeconds()),
            0u);
  ASSERT_EQ(scanner.Ack().state, protocol::AckState::kQueued);
  // Until a query that began with the builder idle (no wall-clock deadline; CTest's timeout bounds it).
  uint32_t version = 1;
  for (bool was_building = true; version == 1 && was_building;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    was_building = service.building();
    ASSERT_GT(crane.Joints(q, SteadySeconds()), 0u);
    version = crane.Report().environment_version;
  }
  ASSERT_EQ(version, 2u) << "the update was not applied";
  // Nothing of the plate reached the cloud (the distances cannot tell: the area's floor is a wall
  // for the links, nearer than anything beyond it).
  const PointCloud& cloud = service.environment().cloud;
  ASSERT_GT(cloud.size(), 0u);
  std::size_t below = 0;
  for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) below += cloud.PointInW(i).z() < plate_z + 0.01;
  EXPECT_EQ(below, 0u) << "points of the plate outside the working area are in the environment";
  const auto& g = crane.Report().pairs[0];
  EXPECT_TRUE(g.clearance_terms & kTermMappedBoundary) << "the area's floor, 0.06 m under the grabber, is its nearest obstacle";
}

TEST(CollisionService, LogLinesOfAbandonedUpdatesAreRateLimited) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.log_first = 3;
  config.log_every = 1000000;
  Lines log;
  CollisionService service(config);
  service.set_log(&Lines::Sink, &log);
  Sender scanner(&service, ScannerKey(config));
  const double now = SteadySeconds();
  scanner.Handshake(now);
  // Abandoned updates (each chunk starts another): logged 3 times, not 100.
  for (uint32_t id = 1; id <= 100; ++id) {
    protocol::EnvironmentChunk chunk;
    chunk.update_id = id;
    chunk.chunk_count = 2;
    chunk.num_points = 1;
    const float point[3] = {3.f, 0.f, 1.f};
    ASSERT_GT(scanner.Deliver(protocol::EncodeEnvironmentChunk(scanner.Next(MessageType::kEnvironmentChunk), chunk, point,
                                                               scanner.out_.data(), scanner.out_.size()),
                              now),
              0u);
  }
  service.FlushLog();
  {
    std::size_t abandoned = 0;
    std::lock_guard<std::mutex> lock(log.mutex);
    for (const auto& l : log.lines) abandoned += l.find("abandoned") != std::string::npos;
    EXPECT_EQ(abandoned, 3u);
  }
}

}  // namespace
}  // namespace craneguard
