// The per-cycle path allocates nothing: forward kinematics and Jacobians here; the distance
// queries and the controller step join as they are built.

#include <gtest/gtest.h>

#include <thread>

#include "craneguard/client/remote_world.h"
#include "craneguard/control/apf_controller.h"
#include "craneguard/server/udp_server.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"
#include "rt/allocation_counter.h"
#include "server/serving_thread.h"
#include "test_paths.h"

namespace craneguard {
namespace {

#if defined(__SANITIZE_THREAD__)
constexpr bool kThreadSanitized = true;
#else
constexpr bool kThreadSanitized = false;
#endif

TEST(NoAllocation, CounterSeesAnAllocation) {
  const std::size_t before = test::AllocationCount();
  auto* p = new std::vector<int>(100);
  delete p;
  EXPECT_GT(test::AllocationCount(), before);  // the counter itself works
  if (test::CountsMalloc()) {
    const std::size_t b = test::AllocationCount();
    Eigen::VectorXd v(1000);
    v.setZero();
    EXPECT_GT(test::AllocationCount(), b) << "Eigen's heap use must be counted";
  }
}

TEST(NoAllocation, KinematicsCycle) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  Eigen::Matrix3Xd J_G(3, crane.num_actuated());
  Eigen::Matrix3Xd J_O(3, crane.num_actuated());
  const int grabber = crane.FindLink("grabber");
  const std::size_t before = test::AllocationCount();
  for (int cycle = 0; cycle < 1000; ++cycle) {
    q[0] = 0.001 * cycle;
    ComputeForwardKinematics(crane, q, &data);
    ComputeTcpJacobian(crane, data, J_G);
    const Eigen::Vector3d p_WO = data.X_WL[static_cast<std::size_t>(grabber)] * Eigen::Vector3d(0.3, 0, -0.8);
    ComputePointJacobian(crane, data, grabber, p_WO, JacobianColumns::kActuated, J_O);
  }
  EXPECT_EQ(test::AllocationCount(), before);
}

// The paper's workload in miniature: the grabber cloud near a floor-and-box cloud, posed along a
// sweep that crosses the margin both ways, for each real-time point backend.
class NoAllocationBackend : public ::testing::TestWithParam<std::string> {};

TEST_P(NoAllocationBackend, DistanceQueries) {
  auto backend = CreateBackend(ParseBackendConfig("distance: {backend: " + GetParam() + ", margin: 0.3}", "test"));
  SamplerOptions o;
  const PointCloud grabber = SampleSurface(LoadMesh(test::SourcePath("models/hiab_xs033/meshes/grabber.stl")), o).cloud;
  o.num_points = 3000;
  PointCloud box = SampleSurface(MakeBoxMesh({1.0, 1.0, 1.5}), o).cloud;
  backend->AddObject({"grabber", grabber, nullptr, nullptr});
  backend->AddObject({"box", box, nullptr, nullptr});
  backend->AddPair(0, 1);
  PairResult result;
  int within = 0;
  const std::size_t before = test::AllocationCount();
  for (int cycle = 0; cycle < 500; ++cycle) {
    Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
    X_WA.translation() << -1.5 + 0.006 * cycle, 0.2, 1.5;
    backend->ComputeDistance(0, X_WA, Eigen::Isometry3d::Identity(), 0.3, &result);
    within += result.within_margin();
  }
  EXPECT_EQ(test::AllocationCount(), before);
  EXPECT_GT(within, 10);  // the sweep did reach the expensive, within-margin path
  EXPECT_LT(within, 490);
}

// One whole control cycle of the paper's crane: pose update and every pair query (CollisionWorld),
// then the controller step with its safety layer.
TEST(NoAllocation, WorldUpdateAndControllerStep) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  SamplerOptions o;
  o.num_points = 3000;
  PointCloud box = SampleSurface(MakeBoxMesh({1.0, 1.0, 1.5}), o).cloud;
  box.points.row(0).array() += 3.3f;
  box.points.row(2).array() += 0.75f;
  CollisionRules rules;
  rules.points_per_link = 500;
  CollisionWorld world(crane, rules, {"box", box, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: eobb, margin: 0.3}", "test")));
  // The mapped volume's boundary: its +y face is near the grabber at the start of the slew.
  world.SetMappedVolume({Eigen::Vector3d(-1.0, -2.0, -0.04), Eigen::Vector3d(5.3, 2.1, 4.0)});
  ApfController controller(crane, ApfParams{});
  // And the safety filter with slow, delayed hydraulics (its hard-brake and stop paths).
  ActuatorParams sluggish;
  sluggish.time_constant = 0.4;
  sluggish.command_delay = 0.03;
  sluggish.max_acceleration_factor = 1.0;
  sluggish.deadband = 0.15;
  sluggish.deadband_compensation = false;
  ApfController slow(crane, ApfParams{}, sluggish);
  // And told that the crane's hydraulics lie in a box around those (three stop predictions).
  ActuatorUncertainty spread;
  spread.time_constant = {0.3, 0.6};
  spread.command_delay = {0.0, 0.06};
  spread.deadband = {0.1, 0.2};
  spread.max_acceleration_factor = {0.7, 1.5};
  spread.pendulum_length = {0.5, 0.7};
  ApfController told(crane, ApfParams{}, sluggish, spread);
  Eigen::VectorXd q(6), u(4), u_slow(4), u_told(4);
  int filtered = 0, filtered_told = 0;
  q << 0.6, 0.675, -1.35, 0.1, -0.676, 0.0;
  int near = 0, walls = 0;
  const std::size_t before = test::AllocationCount();
  for (int cycle = 0; cycle < 300; ++cycle) {
    q[0] = 0.6 - 0.002 * cycle;  // slews the grabber past the box
    world.Update(q);
    controller.Step(world, q, Eigen::Vector3d(4.4, -0.4, 1.6), true, u);
    ApfStepInfo info;
    slow.Step(world, q, Eigen::Vector3d(4.4, -0.4, 1.6), true, u_slow, &info);
    filtered += info.filter.changed;
    if (cycle % 50 == 0) slow.StopStep(u_slow);
    told.Step(world, q, Eigen::Vector3d(4.4, -0.4, 1.6), true, u_told, &info);
    filtered_told += info.filter.changed;
    near += world.MinDistance() < 0.3;
    for (const PairResult& r : world.results()) walls += (r.clearance_terms & kTermMappedBoundary) != 0;
  }
  EXPECT_EQ(test::AllocationCount(), before);
  EXPECT_GT(near, 10);
  EXPECT_GT(walls, 0) << "the mapped-volume path must be exercised";
  EXPECT_GT(filtered, 0) << "the filter's correction path must be exercised";
  EXPECT_GT(filtered_told, 0) << "the uncertain plants' path must be exercised";
}

// The server's cycle: a joint-state datagram in, the primary world's queries and the monitor's
// share, the report out — and the client's side of it: send, wait, decode, results for the
// controller, the controller step (or its stop ramp).
TEST(NoAllocation, ServerCycleAndRemoteControllerCycle) {
  ServerConfig config = ServerConfig::Load(test::SourcePath("configs/paper_server.yaml"));
  ASSERT_TRUE(config.monitor.enabled);
  config.limits.query_deadline = 10;
  CollisionService service(config);
  service.set_log([](void*, const char*) {}, nullptr);
  UdpServer server(&service, "127.0.0.1", 0);
  auto serving = std::make_unique<test::ServingThread>(&server);
  ClientOptions o;
  o.port = server.port();
  o.timeout = kThreadSanitized ? 60.0 : 1.0;  // a query takes ~0.1-1 s under TSan: no cycle may be lost to it
  o.key = config.clients.at(0).key;  // the crane: joint_sensor and controller
  ServerClient client(o);
  RemoteWorld remote(service.model(), &client);
  ApfController controller(service.model(), config.scenario.controller);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6), u = Eigen::VectorXd::Zero(4);
  q << 0.0, 0.433, -0.756, 0.745, -0.323, 0.0;
  uint64_t flagged = 0;
  int within = 0;
  remote.Update(q);  // first contact outside the count (the kernel's socket buffers, the session challenge)
  ClientKey forger = o.key;  // a copy allocates (its file name): made before the count
  forger.key[0] ^= 1;
  const std::size_t before = test::AllocationCount();
  for (int cycle = 0; cycle < 200; ++cycle) {
    q[0] = -0.2 + 0.002 * cycle;
    const uint32_t flags = remote.Update(q);
    if (flags == 0) controller.Step(remote.kinematics(), remote.pairs(), remote.results(), q, Eigen::Vector3d(4.4, -0.4, 1.6), true, u);
    else controller.StopStep(u);
    flagged += flags != 0;
    for (const auto& r : remote.results()) within += r.within_margin();
  }
  const std::size_t after_cycles = test::AllocationCount();
  // The service's Handle is for one thread: stop the serving thread before calling it here.
  serving.reset();
  const std::size_t before_rejects = test::AllocationCount();
  // A bad datagram is rejected (and logged) without allocating either; so are a forged one, a
  // replayed one, and one from an earlier server run (answered with a challenge).
  const uint8_t garbage[40] = {1, 2, 3};
  static uint8_t reply[protocol::kMaxDatagram];  // static: no heap inside the count
  service.Handle(garbage, sizeof garbage, 1, SteadySeconds(), reply, sizeof reply);
  uint8_t datagram[256];
  protocol::TimeRequest request;
  protocol::Header h = client.NextHeader(protocol::MessageType::kReportRequest);
  std::size_t n = protocol::EncodeTimeRequest(h, request, datagram, sizeof datagram);
  auth::Seal(forger, datagram, n);
  EXPECT_EQ(service.Handle(datagram, n, 1, SteadySeconds(), reply, sizeof reply), 0u);
  auth::Seal(o.key, datagram, n);
  EXPECT_GT(service.Handle(datagram, n, 1, SteadySeconds(), reply, sizeof reply), 0u);
  EXPECT_GT(service.Handle(datagram, n, 1, SteadySeconds(), reply, sizeof reply), 0u);  // replayed: challenged
  h = client.NextHeader(protocol::MessageType::kReportRequest);
  h.peer_session ^= 0x100;
  n = protocol::EncodeTimeRequest(h, request, datagram, sizeof datagram);
  auth::Seal(o.key, datagram, n);
  EXPECT_GT(service.Handle(datagram, n, 1, SteadySeconds(), reply, sizeof reply), 0u);  // challenged
  const std::size_t after = test::AllocationCount();
  EXPECT_EQ(after_cycles, before);
  EXPECT_EQ(after, before_rejects);
  EXPECT_EQ(flagged, 0u);
  EXPECT_EQ(service.rejected(protocol::Reject::kBadMac), 1u);
  EXPECT_EQ(service.rejected(protocol::Reject::kReplayed), 1u);
  EXPECT_EQ(service.rejected(protocol::Reject::kStaleSession), 2u);  // first contact and the forged session
  EXPECT_EQ(service.counter(protocol::Counter::kMonitorChecks), 202u * 2u);  // 201 joint states, 1 report request
  EXPECT_GT(within, 100) << "the sweep must exercise the within-margin path";
}

INSTANTIATE_TEST_SUITE_P(Backends, NoAllocationBackend, ::testing::Values("eobb", "brute", "dualtree", "nanoflann_exact"),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace craneguard
