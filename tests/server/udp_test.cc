// The collision server over real UDP sockets on loopback: the paper scenario driven through it
// at 100 Hz equals the in-process run, a load of 100 000 requests loses no reply, and the faults
// a deployment meets (a silent sensor, a killed server, garbage on the port) behave as specified.

#include <signal.h>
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
#include "craneguard/server/udp_server.h"
#include "server/free_port.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using protocol::Counter;

ServerConfig PaperConfig() { return ServerConfig::Load(test::SourcePath("configs/paper_server.yaml")); }

Eigen::VectorXd AtStart() {
  Eigen::VectorXd q(6);
  q << 0.631079388, 0.675092454, -1.35091948, 0.098166979, -0.675827029, 0;
  return q;
}

// A server on a free loopback port, serving on its own thread.
class LocalServer {
 public:
  explicit LocalServer(const ServerConfig& config) : service_(config), server_(&service_, "127.0.0.1", 0) {
    service_.set_log([](void*, const char*) {}, nullptr);  // the tests count; they do not read logs
    thread_ = std::thread([this] { server_.Run(); });
  }
  ~LocalServer() {
    server_.Stop();
    thread_.join();
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(server_.port()); }
  ClientOptions client_options(double timeout = 0.5) const {
    ClientOptions o = ParseServerAddress(address());
    o.timeout = timeout;
    return o;
  }
  CollisionService& service() { return service_; }

 private:
  CollisionService service_;
  UdpServer server_;
  std::thread thread_;
};

TEST(UdpServer, PaperScenarioThroughTheServerAt100HzMatchesTheInProcessRun) {
  ServerConfig config = PaperConfig();
  ASSERT_TRUE(config.monitor.enabled);  // the shipped configuration, monitor included
  config.limits.query_deadline = 1.0;   // a busy test machine must not turn a slow cycle into a stop
  LocalServer server(config);

  RunOptions in_process;
  const RunResult local = RunScenario(config.scenario, in_process);
  RunOptions remote;
  remote.server = server.address();
  remote.server_timeout = 1.0;
  remote.realtime = true;  // 100 Hz on the wall clock, as a control unit would
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult through = RunScenario(config.scenario, remote);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  EXPECT_EQ(through.stop_cycles, 0);
  ASSERT_EQ(through.cycles, local.cycles);
  // Paced: never faster than 100 Hz; and, unless sanitizers slow every cycle down, not slower.
  EXPECT_GE(wall, 0.99 * through.cycles * config.scenario.control_period);
#if !defined(__SANITIZE_ADDRESS__)
  EXPECT_LE(wall, 1.1 * through.cycles * config.scenario.control_period) << "the loop did not keep 100 Hz";
#endif
  std::printf("through the server: %d cycles in %.2f s of wall time (%.1f Hz)\n", through.cycles, wall, through.cycles / wall);
  ASSERT_EQ(through.goals.size(), local.goals.size());
  for (std::size_t g = 0; g < local.goals.size(); ++g) {
    EXPECT_TRUE(through.goals[g].reached);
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
  EXPECT_GT(server.service().counter(Counter::kMonitorChecks), 26u * 100u);
}

TEST(UdpServer, HundredThousandRequestsWithoutALostReply) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;  // the primary channel's own capacity
  config.limits.query_deadline = 1.0;
  LocalServer server(config);
  ServerClient client(server.client_options(0.5));
  const uint64_t requests = 100000;
  const double bound_s = 240;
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
  config.limits.query_deadline = 1.0;
  LocalServer server(config);
  ServerClient client(server.client_options(0.5));
  auto report = std::make_unique<protocol::DistanceReport>();
  ASSERT_EQ(client.Query(Eigen::VectorXd::Zero(6), 0, report.get()), 0u);
  const auto reference = *report;

  // Another process floods the port with random bytes, damaged copies of valid datagrams and
  // replays, from its own socket.
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> garbage_sent{0};
  std::thread attacker([&] {
    ServerClient raw(server.client_options());
    std::mt19937_64 rng(11);
    std::vector<uint8_t> valid(protocol::kMaxDatagram);
    protocol::JointState m;
    m.num_positions = 6;
    protocol::Header h;
    h.session = 5;
    h.sequence = 1;
    const std::size_t n = protocol::EncodeJointState(h, m, valid.data(), valid.size());
    raw.SendRaw(valid.data(), n);  // one valid request: its repeats below are replays
    std::vector<uint8_t> buf(2048);
    while (!stop.load()) {
      std::size_t size = 0;
      switch (rng() % 3) {
        case 0:
          size = rng() % buf.size();
          for (std::size_t i = 0; i < size; ++i) buf[i] = static_cast<uint8_t>(rng());
          break;
        case 1:
          std::copy(valid.begin(), valid.begin() + static_cast<std::ptrdiff_t>(n), buf.begin());
          size = n;
          buf[rng() % n] ^= static_cast<uint8_t>(1 + rng() % 255);
          break;
        default:
          std::copy(valid.begin(), valid.begin() + static_cast<std::ptrdiff_t>(n), buf.begin());
          size = n;
          break;
      }
      if (raw.SendRaw(buf.data(), size)) garbage_sent.fetch_add(1);
      if (garbage_sent.load() % 64 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  int answered = 0;
  for (int i = 0; i < 2000; ++i) {
    const uint32_t flags = client.Query(Eigen::VectorXd::Zero(6), 0, report.get());
    ASSERT_EQ(flags, 0u) << "request " << i;
    ASSERT_EQ(report->num_pairs, reference.num_pairs);
    for (int k = 0; k < report->num_pairs; ++k)
      ASSERT_EQ(report->pairs[static_cast<std::size_t>(k)].distance, reference.pairs[static_cast<std::size_t>(k)].distance);
    ++answered;
  }
  stop.store(true);
  attacker.join();
  EXPECT_EQ(answered, 2000);
  EXPECT_GT(garbage_sent.load(), 1000u);
  // Every garbage datagram is counted as rejected (allow the last few to drain).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (server.service().counter(Counter::kRejected) < garbage_sent.load() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server.service().counter(Counter::kRejected), garbage_sent.load());
  EXPECT_GT(server.service().rejected(protocol::Reject::kReplayed), 0u);
  EXPECT_GT(server.service().rejected(protocol::Reject::kBadChecksum), 0u);
}

TEST(UdpServer, AClientThatStopsSendingMakesTheServerReportStaleJoints) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.joint_max_age = 0.05;
  config.limits.query_deadline = 1.0;
  LocalServer server(config);
  ServerClient sensor(server.client_options()), controller(server.client_options());
  auto report = std::make_unique<protocol::DistanceReport>();
  auto status = std::make_unique<protocol::StatusReply>();
  ASSERT_EQ(sensor.Query(AtStart(), 0.0, report.get()), 0u);
  ASSERT_EQ(controller.RequestReport(report.get()), 0u);
  std::this_thread::sleep_for(std::chrono::milliseconds(120));  // the sensor goes quiet
  EXPECT_EQ(controller.RequestReport(report.get()), uint32_t{protocol::kStaleJoints});
  EXPECT_GT(report->joint_age, 0.1);
  ASSERT_TRUE(controller.GetStatus(status.get()));
  EXPECT_EQ(status->flags, uint32_t{protocol::kStaleJoints});
  ASSERT_EQ(sensor.Query(AtStart(), 0.0, report.get()), 0u);  // it speaks again
  EXPECT_EQ(controller.RequestReport(report.get()), 0u);
}

TEST(UdpServer, WhenTheServerIsLostTheBundledControllerRampsDownAndSaysWhy) {
  ServerConfig config = PaperConfig();
  config.monitor.enabled = false;
  config.limits.query_deadline = 1.0;
  const RobotModel model = LoadUrdf(config.scenario.model);
  ApfParams params = config.scenario.controller;
  ApfController controller(model, params);
  Eigen::VectorXd q = AtStart(), u = Eigen::VectorXd::Zero(4);
  const Eigen::Vector3d goal(4.4, -0.4, 1.6);
  auto server = std::make_unique<LocalServer>(config);
  ServerClient client(server->client_options(0.01));
  RemoteWorld remote(model, &client);
  for (int cycle = 0; cycle < 100; ++cycle) {  // accelerate towards the goal
    ASSERT_EQ(remote.Update(q), 0u);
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
      // A generous deadline: sanitized builds are slow, and this test is about reconnecting.
      execl(CRANEGUARD_CLI, CRANEGUARD_CLI, "serve", config.c_str(), "--port", p.c_str(), "--query-deadline", "1",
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
  o.timeout = 0.05;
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

}  // namespace
}  // namespace craneguard
