// The collision server over real UDP sockets on loopback: the paper scenario driven through it
// at 100 Hz equals the in-process run, a load of 100 000 requests loses no reply, and the faults
// a deployment meets (a silent sensor, a killed server, garbage on the port, a second process on
// the port, forged answers) behave as specified.
//
// Every thread a test starts is joined on every path (LocalServer, std::jthread), and the
// timeouts are far above a reply's time even under sanitizers on a loaded machine: what the
// tests count (answers, rejections) is what they assert, not how fast it came.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "craneguard/client/load_probe.h"
#include "craneguard/client/remote_world.h"
#include "craneguard/common/error.h"
#include "craneguard/control/apf_controller.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/message_auth.h"
#include "craneguard/server/udp_server.h"
#include "server/free_port.h"
#include "server/serving_thread.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using protocol::Counter;

ServerConfig PaperConfig() { return ServerConfig::Load(test::SourcePath("configs/paper_server.yaml")); }
ClientKey DemoKey(const std::string& name) { return LoadKeyFile(test::SourcePath("configs/demo_keys/" + name + ".key")); }

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;  // every request several times slower
#else
constexpr bool kSanitized = false;
#endif
#if defined(__SANITIZE_THREAD__)
constexpr bool kThreadSanitized = true;  // our code 5-15x slower: whole paper runs do not fit a test's time
#else
constexpr bool kThreadSanitized = false;
#endif

Eigen::VectorXd AtStart() {
  Eigen::VectorXd q(6);
  q << 0.631079388, 0.675092454, -1.35091948, 0.098166979, -0.675827029, 0;
  return q;
}

// A server on a free loopback port, serving on its own thread (stopped and joined on every path).
class LocalServer {
 public:
  explicit LocalServer(const ServerConfig& config) : service_(config), server_(&service_, "127.0.0.1", 0), serving_(&server_) {}
  std::string address() const { return "127.0.0.1:" + std::to_string(server_.port()); }
  int port() const { return server_.port(); }
  ClientOptions client_options(double timeout = 2.0, const std::string& key = "crane") const {
    ClientOptions o = ParseServerAddress(address());
    o.timeout = timeout;
    o.key = DemoKey(key);
    return o;
  }
  CollisionService& service() { return service_; }

 private:
  struct Quiet {  // the tests count; they do not read logs
    explicit Quiet(CollisionService* s) { s->set_log([](void*, const char*) {}, nullptr); }
  };
  CollisionService service_;
  Quiet quiet_{&service_};
  UdpServer server_;
  test::ServingThread serving_;
};

TEST(UdpServer, PaperScenarioThroughTheServerAt100HzMatchesTheInProcessRun) {
  ServerConfig config = PaperConfig();
  ASSERT_TRUE(config.monitor.enabled);  // the shipped configuration, monitor included
  config.limits.query_deadline = 30.0;  // a busy test machine must not turn a slow cycle into a stop
  // Under ThreadSanitizer (a query takes ~0.1-1 s there) the first second of the first goal: the
  // same threads and messages, and the same bit-for-bit comparison, in a thirtieth of the cycles.
  if (kThreadSanitized) {
    config.scenario.goals.resize(1);
    config.scenario.goals[0].time_limit = 1.0;
  }
  LocalServer server(config);

  RunOptions in_process;
  const RunResult local = RunScenario(config.scenario, in_process);
  RunOptions remote;
  remote.server = server.address();
  remote.server_key = test::SourcePath("configs/demo_keys/crane.key");
  remote.server_timeout = kThreadSanitized ? 60.0 : 1.0;  // a query takes ~0.1-1 s under TSan
  remote.realtime = true;  // 100 Hz on the wall clock, as a control unit would
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult through = RunScenario(config.scenario, remote);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  EXPECT_EQ(through.stop_cycles, 0);
  ASSERT_EQ(through.cycles, local.cycles);
  // Paced: never faster than 100 Hz. Whether it keeps 100 Hz depends on the machine (a loaded
  // 2-core machine ran it at 17 Hz): printed and recorded, not asserted; the trajectory is the
  // same whatever the rate, which is what is asserted below.
  EXPECT_GE(wall, 0.99 * through.cycles * config.scenario.control_period);
  std::printf("through the server: %d cycles in %.2f s of wall time (%.1f Hz)\n", through.cycles, wall, through.cycles / wall);
  ::testing::Test::RecordProperty("rate_hz", std::to_string(through.cycles / wall));
  ASSERT_EQ(through.goals.size(), local.goals.size());
  for (std::size_t g = 0; g < local.goals.size(); ++g) {
    EXPECT_TRUE(kThreadSanitized || local.goals[g].reached);
    EXPECT_EQ(through.goals[g].reached, local.goals[g].reached);
    EXPECT_EQ(through.goals[g].time_s, local.goals[g].time_s);
  }
  EXPECT_FALSE(through.collided);
  EXPECT_EQ(through.judge_min_clearance, local.judge_min_clearance);
  EXPECT_EQ(through.path_length, local.path_length);
  ASSERT_EQ(through.log.size(), local.log.size());
  for (std::size_t i = 0; i < local.log.size(); ++i) {
    ASSERT_EQ((through.log[i].q - local.log[i].q).cwiseAbs().maxCoeff(), 0.0) << "cycle " << i;
    ASSERT_EQ(through.log[i].backend_min, local.log[i].backend_min) << "cycle " << i;
  }
  EXPECT_EQ(server.service().counter(Counter::kDisagreements), 0u);
  EXPECT_GT(server.service().counter(Counter::kMonitorChecks), kThreadSanitized ? 26u * 2u : 26u * 100u);
}

TEST(UdpServer, HundredThousandRequestsWithoutALostReply) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;  // the primary channel's own capacity
  config.limits.query_deadline = 30.0;  // a starved test machine must not turn a slow query into a stop
  LocalServer server(config);
  ServerClient client(server.client_options(2.0));
  // Under a sanitizer every request is several times slower: a fifth of them, within CTest's limit.
  const uint64_t requests = kSanitized ? 20000 : 100000;
  const double bound_s = 250;
  const LoadResult r = RunLoad(&client, AtStart(), requests, bound_s);
  std::vector<double> rtt = r.round_trip;
  std::sort(rtt.begin(), rtt.end());
  ASSERT_FALSE(rtt.empty());
  const double median = rtt[rtt.size() / 2], p99 = rtt[rtt.size() * 99 / 100], max = rtt.back();
  std::printf("load: %llu requests in %.2f s, %.0f requests/s, %llu lost; round trip median %.1f us, p99 %.1f us, max %.1f us\n",
              static_cast<unsigned long long>(r.sent), r.seconds, r.rate(), static_cast<unsigned long long>(r.lost), median * 1e6,
              p99 * 1e6, max * 1e6);
  ::testing::Test::RecordProperty("rate_hz", std::to_string(r.rate()));
  ::testing::Test::RecordProperty("rtt_median_us", std::to_string(median * 1e6));
  ::testing::Test::RecordProperty("rtt_p99_us", std::to_string(p99 * 1e6));
  ::testing::Test::RecordProperty("rtt_max_us", std::to_string(max * 1e6));
  EXPECT_EQ(r.sent, requests) << "not all requests were sent within " << bound_s << " s";
  EXPECT_EQ(r.lost, 0u);
  EXPECT_EQ(r.answered, requests);
  EXPECT_EQ(r.flagged, 0u);
  EXPECT_EQ(server.service().counter(Counter::kJointStates), requests);
}

TEST(UdpServer, GarbageOnThePortIsCountedAndDoesNotDisturbARunningClient) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.query_deadline = 30.0;  // a starved test machine must not turn a slow query into a stop
  LocalServer server(config);
  ServerClient client(server.client_options(5.0));
  auto report = std::make_unique<protocol::DistanceReport>();
  ASSERT_EQ(client.Query(Eigen::VectorXd::Zero(6), 0, report.get()), 0u);
  const auto reference = *report;

  // Another process floods the port with random bytes, damaged copies of valid datagrams,
  // forgeries under the crane's key id and replays of the crane's own datagrams, from its own
  // socket. It sends a burst of kBurst with every request the client makes, interleaved with it:
  // the flood scales with the server's progress, so however slow the machine (a sanitizer, a CPU
  // hog) the client's request waits behind at most a burst, never behind a backlog that outgrows
  // its timeout. What is asserted are counts: every answer right, every datagram rejected.
  constexpr int kRequests = 2000, kBurst = 32;
  std::atomic<int> requests_done{0};
  std::atomic<uint64_t> garbage_sent{0};
  std::jthread attacker([&](std::stop_token stop) {
    // The operator's client: its one genuine report request, captured, is replayed below.
    ServerClient raw(server.client_options(2.0, "operator"));
    auto status = std::make_unique<protocol::StatusReply>();
    if (!raw.GetStatus(status.get())) ADD_FAILURE() << "the operator got no status";  // learns the server's session
    std::vector<uint8_t> replay(protocol::kMaxDatagram);
    const std::size_t replay_size =
        protocol::EncodeTimeRequest(raw.NextHeader(protocol::MessageType::kReportRequest), {1}, replay.data(), replay.size());
    auth::Seal(DemoKey("operator"), replay.data(), replay_size);
    raw.SendRaw(replay.data(), replay_size);  // accepted once: its repeats are replays
    std::mt19937_64 rng(11);
    std::vector<uint8_t> valid(protocol::kMaxDatagram);
    protocol::JointState m;
    m.num_positions = 6;
    protocol::Header h = raw.NextHeader(protocol::MessageType::kJointState);
    h.peer_session = 0;
    const std::size_t n = protocol::EncodeJointState(h, m, valid.data(), valid.size());
    ClientKey forged = DemoKey("crane");
    forged.key[3] ^= 0x20;
    std::vector<uint8_t> buf(2048);
    int bursts = 0;
    while (!stop.stop_requested() && bursts < kRequests) {
      if (requests_done.load() < bursts) {
        std::this_thread::yield();
        continue;
      }
      ++bursts;
      for (int k = 0; k < kBurst; ++k) {
        std::size_t size = 0;
        switch (rng() % 4) {
          case 0:  // random bytes
            size = rng() % buf.size();
            for (std::size_t i = 0; i < size; ++i) buf[i] = static_cast<uint8_t>(rng());
            break;
          case 1:  // a sealed datagram with one byte damaged
            std::copy(valid.begin(), valid.begin() + static_cast<std::ptrdiff_t>(n), buf.begin());
            auth::Seal(DemoKey("crane"), buf.data(), n);
            size = n;
            buf[rng() % n] ^= static_cast<uint8_t>(1 + rng() % 255);
            break;
          case 2:  // a forgery: the crane's id, another key
            std::copy(valid.begin(), valid.begin() + static_cast<std::ptrdiff_t>(n), buf.begin());
            auth::Seal(forged, buf.data(), n);
            size = n;
            break;
          default:  // the operator's request, replayed
            std::copy(replay.begin(), replay.begin() + static_cast<std::ptrdiff_t>(replay_size), buf.begin());
            size = replay_size;
            break;
        }
        if (raw.SendRaw(buf.data(), size)) garbage_sent.fetch_add(1);
      }
    }
  });
  int answered = 0, wrong = 0, lost = 0;
  for (int i = 0; i < kRequests; ++i) {
    const uint32_t flags = client.Query(Eigen::VectorXd::Zero(6), 0, report.get());
    if (flags & protocol::kLostServer) {
      ++lost;
    } else {
      ++answered;
      if (flags != 0) std::printf("request %d: flags %u\n", i, flags);
      bool same = flags == 0 && report->num_pairs == reference.num_pairs;
      for (int k = 0; same && k < report->num_pairs; ++k)
        same = report->pairs[static_cast<std::size_t>(k)].distance == reference.pairs[static_cast<std::size_t>(k)].distance;
      wrong += !same;
    }
    requests_done.fetch_add(1);
  }
  attacker.request_stop();
  attacker.join();
  std::printf("garbage: %d requests, %d answered, %d lost, %d wrong; %llu garbage datagrams\n", kRequests, answered, lost, wrong,
              static_cast<unsigned long long>(garbage_sent.load()));
  EXPECT_EQ(wrong, 0) << "an answer was disturbed";
  EXPECT_EQ(lost, 0) << "requests waited longer than 5 s behind at most " << kBurst << " garbage datagrams";
  // Sends that found the socket buffer full are not counted (SendRaw does not block): on a
  // loaded machine as few as 10272 of the 64000 went out, and a floor of 10000 failed a full
  // ctest run. What matters is garbage between every request and the next, on average.
  EXPECT_GT(garbage_sent.load(), static_cast<uint64_t>(kRequests));
  // Every garbage datagram is counted as rejected (the last burst may still be in the socket).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (server.service().counter(Counter::kRejected) < garbage_sent.load() + 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  // + 2: the client's and the operator's first contacts, answered with a session challenge.
  EXPECT_EQ(server.service().counter(Counter::kRejected), garbage_sent.load() + 2);
  EXPECT_GT(server.service().rejected(protocol::Reject::kReplayed), 0u);
  EXPECT_GT(server.service().rejected(protocol::Reject::kBadChecksum), 0u);
  EXPECT_GT(server.service().rejected(protocol::Reject::kBadMac), 0u);
  EXPECT_EQ(server.service().counter(Counter::kJointStates), static_cast<uint64_t>(kRequests) + 1);
}

TEST(UdpServer, AClientThatStopsSendingMakesTheServerReportStaleJoints) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  // Ages far above a request's time on a loaded machine, so "fresh" holds under sanitizers too.
  config.limits.joint_max_age = 1.0;
  config.limits.query_deadline = 30.0;  // a starved test machine must not turn a slow query into a stop
  LocalServer server(config);
  ServerClient sensor(server.client_options(2.0, "crane")), controller(server.client_options(2.0, "operator"));
  auto report = std::make_unique<protocol::DistanceReport>();
  auto status = std::make_unique<protocol::StatusReply>();
  ASSERT_EQ(sensor.Query(AtStart(), 0.0, report.get()), 0u);
  ASSERT_EQ(controller.RequestReport(report.get()), 0u);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the sensor goes quiet
  EXPECT_EQ(controller.RequestReport(report.get()), uint32_t{protocol::kStaleJoints});
  EXPECT_GT(report->joint_age, 1.0);
  ASSERT_TRUE(controller.GetStatus(status.get()));
  EXPECT_EQ(status->flags, uint32_t{protocol::kStaleJoints});
  ASSERT_EQ(sensor.Query(AtStart(), 0.0, report.get()), 0u);  // it speaks again
  EXPECT_EQ(controller.RequestReport(report.get()), 0u);
}

TEST(UdpServer, WhenTheServerIsLostTheBundledControllerRampsDownAndSaysWhy) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.query_deadline = 30.0;  // a starved test machine must not turn a slow query into a stop
  const RobotModel model = LoadUrdf(config.scenario.model);
  ApfParams params = config.scenario.controller;
  ApfController controller(model, params);
  Eigen::VectorXd q = AtStart(), u = Eigen::VectorXd::Zero(4);
  const Eigen::Vector3d goal(4.4, -0.4, 1.6);
  auto server = std::make_unique<LocalServer>(config);
  ServerClient client(server->client_options(0.2));  // far above a reply's time, also under sanitizers
  RemoteWorld remote(model, &client);
  for (int cycle = 0; cycle < 100; ++cycle) {  // accelerate towards the goal
    // A starved machine may answer a cycle later than the timeout: that cycle is asked again
    // (this test is about what follows the loss, not about the machine's speed).
    uint32_t flags = protocol::kLostServer;
    for (int attempt = 0; attempt < 50 && flags == protocol::kLostServer; ++attempt) flags = remote.Update(q);
    ASSERT_EQ(flags, 0u);
    controller.Step(remote.kinematics(), remote.pairs(), remote.results(), q, goal, true, u);
  }
  const Eigen::VectorXd moving = u;
  ASSERT_GT(moving.norm(), 0.05);
  server.reset();  // the server goes away
  Eigen::VectorXd last = u;
  int ramp_cycles = 0;
  for (int cycle = 0; cycle < 60; ++cycle) {
    const uint32_t flags = remote.Update(q);
    ASSERT_EQ(flags, uint32_t{protocol::kLostServer});
    char why[64];
    protocol::FlagsToString(flags, why, sizeof why);
    EXPECT_STREQ(why, "lost_server");
    const bool stopped = controller.StopStep(u);
    EXPECT_LE((u - last).norm(), moving.norm() * params.control_period / params.stop_ramp_time + 1e-9) << "a jump";
    last = u;
    if (stopped) break;
    ++ramp_cycles;
  }
  EXPECT_TRUE(u.isZero());
  EXPECT_EQ(ramp_cycles + 1, static_cast<int>(std::lround(params.stop_ramp_time / params.control_period)));
}

// The CLI server as a separate process, so it can be killed for real.
class ServerProcess {
 public:
  explicit ServerProcess(int port) {
    pid_ = fork();
    if (pid_ == 0) {
      const std::string config = test::SourcePath("configs/paper_server.yaml");
      const std::string p = std::to_string(port);
      freopen("/dev/null", "w", stdout);
      // A generous deadline: sanitized builds are slow (a query takes 1-1.6 s under TSan), and
      // this test is about reconnecting.
      const char* deadline = kThreadSanitized ? "10" : "1";
      execl(CRANEGUARD_CLI, CRANEGUARD_CLI, "serve", config.c_str(), "--port", p.c_str(), "--query-deadline", deadline,
            static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  void Kill() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }
  ~ServerProcess() { Kill(); }

 private:
  pid_t pid_ = -1;
};

// Queries until one is answered (the server starting up) or the time is over.
uint32_t QueryUntilAnswered(ServerClient* client, protocol::DistanceReport* report, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  uint32_t flags = protocol::kLostServer;
  while (std::chrono::steady_clock::now() < deadline && (flags = client->Query(AtStart(), 0, report)) == protocol::kLostServer) {
  }
  return flags;
}

TEST(UdpServer, AKilledAndRestartedServerIsFoundAgainByTheClient) {
  const int port = test::FreeUdpPort();
  ClientOptions o;
  o.port = port;
  o.timeout = kThreadSanitized ? 10.0 : 0.5;  // longer than a query: an answer is never given up on
  o.key = DemoKey("crane");
  ServerClient client(o);
  auto report = std::make_unique<protocol::DistanceReport>();
  {
    ServerProcess server(port);
    ASSERT_EQ(QueryUntilAnswered(&client, report.get(), 120), 0u) << "the server did not come up";
    const double before = report->pairs[0].distance;
    server.Kill();
    // Gone: every request reports lost_server within its timeout.
    for (int i = 0; i < 5; ++i) EXPECT_EQ(client.Query(AtStart(), 0, report.get()), uint32_t{protocol::kLostServer});
    EXPECT_EQ(report->num_pairs, 0);
    ServerProcess restarted(port);
    ASSERT_EQ(QueryUntilAnswered(&client, report.get(), 120), 0u) << "the client did not find the restarted server";
    EXPECT_EQ(report->pairs[0].distance, before);
    EXPECT_GE(client.timeouts(), 5u);
  }
}

TEST(UdpServer, ARemoteWorldWithoutAServerNamesTheAddress) {
  ClientOptions o;
  o.port = test::FreeUdpPort();  // nobody listens there
  o.timeout = 0.01;
  o.key = DemoKey("crane");
  ServerClient client(o);
  const RobotModel model = LoadUrdf(test::CraneUrdf());
  try {
    RemoteWorld world(model, &client);
    FAIL() << "no error";
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(o.port)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no collision server answers"), std::string::npos) << e.what();
  }
}

TEST(UdpServer, APortInUseIsAnErrorAndNoSecondProcessCanShareIt) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  LocalServer server(config);
  const std::string where = "127.0.0.1:" + std::to_string(server.port());
  try {
    UdpServer second(&server.service(), "127.0.0.1", server.port());
    FAIL() << "a second server bound " << where;
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
  }
  // Nor can a process that asks to share it (SO_REUSEADDR, SO_REUSEPORT), on this address or on all.
  for (const int option : {SO_REUSEADDR, SO_REUSEPORT}) {
    for (const uint32_t address : {uint32_t{INADDR_LOOPBACK}, uint32_t{INADDR_ANY}}) {
      const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
      ASSERT_GE(s, 0);
      const int one = 1;
      ::setsockopt(s, SOL_SOCKET, option, &one, sizeof one);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<uint16_t>(server.port()));
      a.sin_addr.s_addr = htonl(address);
      EXPECT_NE(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << "option " << option << " address " << address;
      ::close(s);
    }
  }
}

// A process that answers in the server's place (here: on a port the client was pointed at)
// with "all clear" reports cannot make the client believe them: it has not the client's key.
TEST(UdpServer, ForgedAnswersAreDiscardedByTheClient) {
  const int fake = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fake, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fake, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ::getsockname(fake, reinterpret_cast<sockaddr*>(&a), &len);
  ClientOptions o;
  o.port = ntohs(a.sin_port);
  o.timeout = 0.3;
  o.key = DemoKey("crane");
  ClientKey guess = o.key;
  guess.key[0] ^= 1;  // as near as a forger gets: every byte but one
  std::atomic<int> answered{0};
  std::jthread impostor([&](std::stop_token stop) {
    std::vector<uint8_t> in(protocol::kMaxDatagram), out(protocol::kMaxDatagram);
    auto report = std::make_unique<protocol::DistanceReport>();
    while (!stop.stop_requested()) {
      pollfd p{fake, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      sockaddr_in from{};
      socklen_t from_len = sizeof from;
      const ssize_t n = ::recvfrom(fake, in.data(), in.size(), 0, reinterpret_cast<sockaddr*>(&from), &from_len);
      protocol::Header h;
      if (n <= 0 || protocol::DecodeHeader(in.data(), static_cast<std::size_t>(n), &h) != protocol::Reject::kNone) continue;
      // Everything a real answer has (the request's sequence, the client's session and key id)
      // but the MAC, which it seals under its guess; then the same unsealed.
      report->request_sequence = h.sequence;
      report->flags = 0;
      report->num_pairs = 0;
      protocol::Header r;
      r.session = 0xbad;
      r.sequence = 1;
      r.key_id = h.key_id;
      r.peer_session = h.session;
      const std::size_t size = protocol::EncodeDistanceReport(r, *report, out.data(), out.size());
      ::sendto(fake, out.data(), size, 0, reinterpret_cast<sockaddr*>(&from), from_len);
      auth::Seal(guess, out.data(), size);
      ::sendto(fake, out.data(), size, 0, reinterpret_cast<sockaddr*>(&from), from_len);
      answered.fetch_add(1);
    }
  });
  ServerClient client(o);
  auto report = std::make_unique<protocol::DistanceReport>();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(client.Query(AtStart(), 0, report.get()), uint32_t{protocol::kLostServer});
  impostor.request_stop();
  impostor.join();
  ::close(fake);
  EXPECT_EQ(answered.load(), 3);
  EXPECT_EQ(client.discarded(), 6u);
}

}  // namespace
}  // namespace craneguard
