// A collision server keeping a live map (a scenario with perception:): the scans the simulator's
// scanners give, streamed over UDP with ServerClient::SendScan, are merged into the same map the
// simulator keeps in process; every environment pair reports how old the newest data near its
// link is; and something arriving near the crane raises the protective stop, which clears by
// itself once the space has been seen empty again for people.resume_after.
#include <algorithm>
#include <array>
#include <chrono>
#include <memory>
#include <thread>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "craneguard/client/server_client.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/collision_service.h"
#include "craneguard/server/udp_server.h"
#include "craneguard/sim/scenario.h"
#include "server/serving_thread.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using protocol::Counter;

ServerConfig LiveConfig() {
  ServerConfig c = ServerConfig::Load(test::SourcePath("configs/paper_live_server.yaml"));
  c.limits.query_deadline = 1.0;  // a loaded machine or a sanitizer cannot miss it
  c.limits.environment_max_age = 0;
  return c;
}

ClientKey DemoKey(const std::string& name) { return LoadKeyFile(test::SourcePath("configs/demo_keys/" + name + ".key")); }

using Cell = std::tuple<float, float, float>;
std::vector<Cell> Cells(const PointCloud& cloud) {
  std::vector<Cell> c;
  for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) c.emplace_back(cloud.points(0, i), cloud.points(1, i), cloud.points(2, i));
  std::sort(c.begin(), c.end());
  return c;
}

// The service on a loopback port, serving until stopped; its environment may be read once the
// serving thread is gone (the service's threading rule).
struct Served {
  explicit Served(const ServerConfig& config) : service(config), server(&service, "127.0.0.1", 0) {
    service.set_log([](void*, const char*) {}, nullptr);
    serving = std::make_unique<test::ServingThread>(&server);
  }
  ClientOptions Options(const std::string& key) const {
    ClientOptions o = ParseServerAddress("127.0.0.1:" + std::to_string(server.port()));
    o.timeout = 2.0;
    o.key = DemoKey(key);
    return o;
  }
  void Stop() { serving.reset(); }
  CollisionService service;
  UdpServer server;
  std::unique_ptr<test::ServingThread> serving;
};

// Asks for reports until the environment version reaches `version` (the builder merged).
// The simulator's side: its perception at q0 keeping the scanners' raw batches, with the crane
// sampled as the collision world samples it and the links the server watches.
struct Local {
  Local(const Scenario& scenario, const RobotModel& model, const Scene& scene, const CollisionService& service, const Eigen::VectorXd& q0)
      : clouds(SampleRobot(model, Sampling(scenario))) {
    std::vector<const LinkCloud*> cloud_ptrs;
    for (const LinkCloud& c : clouds) cloud_ptrs.push_back(&c);
    for (const WatchedPair& p : service.world().pairs())
      if (p.link_b < 0) watched.push_back(p.link_a);
    perception = std::make_unique<LivePerception>(scenario.perception, model, scene, cloud_ptrs, watched, q0, /*keep_raw_batches=*/true);
  }
  static SamplerOptions Sampling(const Scenario& scenario) {
    SamplerOptions sampling;
    sampling.num_points = scenario.collision.points_per_link;
    sampling.seed = scenario.collision.seed;
    return sampling;
  }
  LivePerception* operator->() const { return perception.get(); }
  std::vector<LinkCloud> clouds;
  std::vector<int> watched;
  std::unique_ptr<LivePerception> perception;
};

uint32_t AwaitVersion(ServerClient& crane, const Eigen::VectorXd& q, uint32_t version, protocol::DistanceReport* report) {
  for (int i = 0; i < 3000; ++i) {
    crane.Query(q, 0.0, report);
    if (report->environment_version >= version) return report->environment_version;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return report->environment_version;
}

TEST(LiveMapServer, StreamedScansAreMergedIntoTheSameMapAsTheSimulatorKeeps) {
  const ServerConfig config = LiveConfig();
  const Scenario& scenario = config.scenario;
  ASSERT_TRUE(scenario.perception.enabled);
  const RobotModel model = LoadUrdf(scenario.model);
  const Scene scene = LoadScene(scenario.scene);
  const Eigen::VectorXd q0 = ScenarioStartConfiguration(scenario, model);

  Served served(config);
  ASSERT_TRUE(served.service.live_map());
  const Local local(scenario, model, scene, served.service, q0);

  ServerClient crane(served.Options("crane")), scanner(served.Options("scanner"));
  auto report = std::make_unique<protocol::DistanceReport>();
  crane.Query(q0, 0.0, report.get());
  EXPECT_TRUE(report->flags & protocol::kStaleEnvironment) << "nothing merged yet: the map cannot be trusted";
  const double free_range = scenario.perception.no_return_as_free ? scenario.perception.map_max_range : 0.0;
  uint32_t version = 1;
  ASSERT_GE(local->raw_batches().size(), 2u) << "the mast's sweep and a revolution of each lidar";
  for (const Scan& batch : local->raw_batches()) {
    ASSERT_EQ(scanner.SendScan(batch, 0.0, free_range), protocol::AckState::kQueued);
    ASSERT_EQ(AwaitVersion(crane, q0, ++version, report.get()), version);
  }
  EXPECT_FALSE(report->flags & protocol::kStaleEnvironment);
  const uint32_t after_start = version;
  // Three merges with the crane standing: the lidars' columns and the mast's sweep go on.
  for (int cycle = 0; cycle < 30; ++cycle) {
    const double t = cycle * scenario.control_period;
    if (!local->Advance(t, t + scenario.control_period, q0, q0)) continue;
    ASSERT_EQ(local->raw_batches().size(), 1u);
    ASSERT_EQ(scanner.SendScan(local->raw_batches()[0], 0.0, free_range), protocol::AckState::kQueued);
    ASSERT_EQ(AwaitVersion(crane, q0, ++version, report.get()), version);
  }
  EXPECT_EQ(version, after_start + 3);
  // Every environment pair says how old the data near its link is: just merged, so well under a second.
  const auto& pairs = served.service.world().pairs();
  int dated = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (pairs[i].link_b >= 0) {
      EXPECT_TRUE(std::isnan(report->pairs[i].data_age)) << pairs[i].name;
      continue;
    }
    EXPECT_GE(report->pairs[i].data_age, 0.0) << pairs[i].name;
    EXPECT_LT(report->pairs[i].data_age, 5.0) << pairs[i].name;
    ++dated;
  }
  EXPECT_GE(dated, 6);
  served.Stop();
  const std::vector<Cell> server_cells = Cells(served.service.environment().cloud), local_cells = Cells(local->Environment().cloud);
  EXPECT_EQ(server_cells.size(), local_cells.size());
  EXPECT_TRUE(server_cells == local_cells) << "the server's map differs from the simulator's";
}

// The worker of paper_person walks in beside the first goal, stands 7 s, and leaves again. With the
// crane standing at its start, a separation widened to reach them (intrusion 2 m: S = 3.95 m)
// must be raised by the server exactly when the simulator's own separation check, on its own
// copy of the map, finds a link within S; and it must clear by itself once they are gone.
TEST(LiveMapServer, ThePeopleSeparationIsKeptFromWhatArrivesAndClearsOnceItHasGone) {
  ServerConfig config = LiveConfig();
  config.scenario.people.intrusion = 2.0;
  config.scenario.people.resume_after = 0.3;
  const Scenario& scenario = config.scenario;
  const RobotModel model = LoadUrdf(scenario.model);
  Scene scene = LoadScene(scenario.scene);
  const Eigen::VectorXd q0 = ScenarioStartConfiguration(scenario, model);
  ASSERT_FALSE(scene.moving.empty());
  // A short walk (the scanners' scene only: the server sees nothing but scans): in at 2 s,
  // standing 7 s, out of the area at 12 s.
  scene.moving[0].path = {{0, {4.6, -2.6, 0.0}}, {2, {4.6, -2.6, 0.0}}, {2.8, {4.6, -1.6, 0.0}},
                          {10, {4.6, -1.6, 0.0}}, {10.8, {4.6, -2.6, 0.0}}, {12, {4.6, -4.0, 0.0}}};

  Served served(config);
  ASSERT_NE(served.service.separation(), nullptr);
  const double S = served.service.separation()->separation;
  EXPECT_NEAR(S, ScenarioSeparation(scenario).separation, 1e-12);
  const Local local(scenario, model, scene, served.service, q0);
  PeopleSeparation reference(model, local.watched, scene.people_zones);
  KinematicsData kin(model);
  ComputeForwardKinematics(model, q0, &kin);

  ServerClient crane(served.Options("crane")), scanner(served.Options("scanner"));
  auto report = std::make_unique<protocol::DistanceReport>();
  crane.Query(q0, 0.0, report.get());
  const double free_range = scenario.perception.no_return_as_free ? scenario.perception.map_max_range : 0.0;
  uint32_t version = 1;
  for (const Scan& batch : local->raw_batches()) {
    ASSERT_EQ(scanner.SendScan(batch, 0.0, free_range), protocol::AckState::kQueued);
    ASSERT_EQ(AwaitVersion(crane, q0, ++version, report.get()), version);
  }
  int stopped = 0, agreed = 0;
  bool was_within = false;
  for (int cycle = 0; cycle * scenario.control_period < 13.5; ++cycle) {  // out of the area at 12 s, forgotten soon after
    const double t = cycle * scenario.control_period;
    if (!local->Advance(t, t + scenario.control_period, q0, q0)) continue;
    ASSERT_EQ(scanner.SendScan(local->raw_batches()[0], 0.0, free_range), protocol::AckState::kQueued);
    ASSERT_EQ(AwaitVersion(crane, q0, ++version, report.get()), version);
    reference.SetFromMap(local->map(), scenario.people);
    int link = -1;
    Eigen::Vector3f cell;
    const double d = reference.Nearest(kin, &link, &cell);
    // The same map, the same links: the same distance to the nearest arrival.
    if (std::isinf(d)) EXPECT_TRUE(std::isinf(report->nearest_arrival)) << "t " << t;
    else EXPECT_NEAR(report->nearest_arrival, d, 1e-6) << "t " << t;
    ++agreed;
    const bool within = d < S;
    if (within) {
      EXPECT_TRUE(report->flags & protocol::kProtectiveStop) << "t " << t << ": a link " << d << " m from an arrival";
      ++stopped;
    }
    was_within = within;
  }
  EXPECT_GT(agreed, 120);
  EXPECT_GT(stopped, 5) << "the worker came within " << S << " m of the crane";
  EXPECT_FALSE(was_within) << "the worker has left and the map has forgotten them";
  // Clear for resume_after (wall time at the server): the flag goes by itself.
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  crane.Query(q0, 0.0, report.get());
  EXPECT_FALSE(report->flags & protocol::kProtectiveStop) << "the flag must clear once every link is clear";
  protocol::StatusReply status;
  ASSERT_TRUE(crane.GetStatus(&status));
  EXPECT_GE(status.counters[static_cast<std::size_t>(Counter::kProtectiveStops)], 1u);
  EXPECT_NEAR(report->separation, S, 1e-12);
}

// A scan that completes before any joint state: the crane's own returns could not be filtered
// out, nor its surroundings declared free where it stands; the update is not merged.
TEST(LiveMapServer, AScanBeforeAnyJointStateIsNotMerged) {
  Served served(LiveConfig());
  ServerClient crane(served.Options("crane")), scanner(served.Options("scanner"));
  Scan scan;
  scan.origins_W.push_back(Eigen::Vector3d(0, 0, 2));
  scan.points.points = Eigen::Vector3f(1, 1, 0.01);
  scan.line.push_back(0);
  ASSERT_EQ(scanner.SendScan(scan, 0.0, 0.0), protocol::AckState::kQueued);
  protocol::StatusReply status;
  for (int i = 0; i < 200 && served.service.building(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  auto report = std::make_unique<protocol::DistanceReport>();
  crane.Query(Eigen::VectorXd::Zero(6), 0.0, report.get());
  EXPECT_EQ(report->environment_version, 1u);
  EXPECT_TRUE(report->flags & protocol::kStaleEnvironment);
  ASSERT_TRUE(crane.GetStatus(&status));
  EXPECT_EQ(status.counters[static_cast<std::size_t>(Counter::kEnvironmentUpdates)], 0u);
}

}  // namespace
}  // namespace craneguard
