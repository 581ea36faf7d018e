// The C interface: the same distances as the C++ world, error codes and messages that name
// what is wrong, and the client's timeout as an explicit lost-server report.

#include "craneguard/c_api.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/udp_server.h"
#include "craneguard/sim/scenario.h"
#include "server/free_port.h"
#include "server/serving_thread.h"
#include "test_paths.h"

namespace craneguard {
namespace {

struct WorldDeleter {
  void operator()(cg_world* w) const { cg_world_destroy(w); }
};
using WorldPtr = std::unique_ptr<cg_world, WorldDeleter>;

WorldPtr PaperWorld() {
  cg_world* w = nullptr;
  EXPECT_EQ(cg_world_create(test::SourcePath("scenarios/paper.yaml").c_str(), &w), CG_OK) << cg_last_error();
  return WorldPtr(w);
}

TEST(CApi, WorldUpdateEqualsTheCppWorld) {
  WorldPtr world = PaperWorld();
  ASSERT_TRUE(world);
  EXPECT_EQ(cg_world_num_positions(world.get()), 6);
  EXPECT_EQ(cg_world_num_actuated(world.get()), 4);
  ASSERT_EQ(cg_world_num_pairs(world.get()), 26);
  EXPECT_STREQ(cg_world_pair_name(world.get(), 0), "grabber/environment");
  EXPECT_EQ(cg_world_pair_name(world.get(), 26), nullptr);
  EXPECT_STREQ(cg_world_backend(world.get()), "eobb");

  const Scenario scenario = Scenario::Load(test::SourcePath("scenarios/paper.yaml"));
  const RobotModel model = LoadUrdf(scenario.model);
  const EnvironmentModel env = BuildScenarioEnvironment(scenario, LoadScene(scenario.scene));
  CollisionWorld cpp(model, scenario.collision, EnvironmentGeometry(env), CreateBackend(scenario.distance));
  cpp.SetMappedVolume(env.mapped_volume_W);
  const double q[6] = {0, 0.433, -0.756, 0.745, -0.323, 0};
  auto report = std::make_unique<cg_report>();
  ASSERT_EQ(cg_world_update(world.get(), q, 6, report.get()), CG_OK);
  EXPECT_STREQ(cg_last_error(), "");
  cpp.Update(Eigen::Map<const Eigen::VectorXd>(q, 6));
  EXPECT_EQ(report->flags, 0u);
  ASSERT_EQ(report->num_pairs, 26);
  int within = 0;
  for (int i = 0; i < 26; ++i) {
    EXPECT_EQ(report->pairs[i].status, static_cast<int>(cpp.results()[static_cast<std::size_t>(i)].status));
    EXPECT_EQ(report->pairs[i].distance, cpp.results()[static_cast<std::size_t>(i)].distance);
    // The certified bound and its terms: the link's covering radius and the scan's own terms.
    EXPECT_EQ(report->pairs[i].clearance_lower_bound, cpp.results()[static_cast<std::size_t>(i)].clearance_lower_bound_m);
    EXPECT_EQ(report->pairs[i].clearance_terms, cpp.results()[static_cast<std::size_t>(i)].clearance_terms);
    EXPECT_LT(report->pairs[i].clearance_lower_bound, report->pairs[i].status == CG_PAIR_WITHIN_MARGIN ? report->pairs[i].distance : 0.3);
    EXPECT_TRUE(report->pairs[i].clearance_terms & CG_TERM_COVERING_A);
    within += report->pairs[i].status == CG_PAIR_WITHIN_MARGIN;
  }
  EXPECT_GT(within, 0);
}

TEST(CApi, StepDrivesTowardsTheGoalAndRampsDownOnBadData) {
  WorldPtr world = PaperWorld();
  ASSERT_TRUE(world);
  double q[6], q_dot[4];
  ASSERT_EQ(cg_world_start_configuration(world.get(), q, 6), CG_OK);
  const double goal[3] = {4.4, -0.4, 1.6};
  auto report = std::make_unique<cg_report>();
  for (int cycle = 0; cycle < 100; ++cycle) {
    ASSERT_EQ(cg_world_step(world.get(), q, 6, goal, q_dot, 4, report.get()), CG_OK) << cg_last_error();
    for (int i = 0; i < 4; ++i) q[cg_world_actuated_position(world.get(), i)] += q_dot[i] * 0.01;
  }
  double speed = 0;
  for (double v : q_dot) speed += v * v;
  ASSERT_GT(std::sqrt(speed), 0.01);
  // A NaN reading: an error and the reason, and the command ramps down rather than jumping.
  double bad[6];
  std::copy(q, q + 6, bad);
  bad[1] = NAN;
  double before[4];
  std::copy(q_dot, q_dot + 4, before);
  EXPECT_EQ(cg_world_step(world.get(), bad, 6, goal, q_dot, 4, report.get()), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(report->flags, CG_FLAG_INVALID_JOINTS);
  EXPECT_NE(std::string(cg_last_error()).find("not finite"), std::string::npos);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NE(q_dot[i], 0.0) << "jumped to zero";
    EXPECT_LT(std::abs(q_dot[i]), std::abs(before[i]) + 1e-12);
  }
}

TEST(CApi, ErrorsNameTheFileOrTheArgument) {
  cg_world* w = reinterpret_cast<cg_world*>(0x1);
  EXPECT_EQ(cg_world_create("/no/such/scenario.yaml", &w), CG_ERROR_LOAD);
  EXPECT_EQ(w, nullptr);
  EXPECT_NE(std::string(cg_last_error()).find("/no/such/scenario.yaml"), std::string::npos) << cg_last_error();
  EXPECT_EQ(cg_world_create(nullptr, &w), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(cg_world_create("x", nullptr), CG_ERROR_INVALID_ARGUMENT);
  // A scenario naming an unknown backend.
  const std::string bad = ::testing::TempDir() + "/bad_backend.yaml";
  {
    std::string text;
    FILE* f = std::fopen(test::SourcePath("scenarios/paper.yaml").c_str(), "r");
    ASSERT_NE(f, nullptr);
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    std::fclose(f);
    text.replace(text.find("backend: eobb"), 13, "backend: nosuch");
    const std::string dir = test::SourcePath("scenarios/");
    for (std::size_t p = 0; (p = text.find("../", p)) != std::string::npos; p += dir.size() + 3) text.replace(p, 3, dir + "../");
    FILE* o = std::fopen(bad.c_str(), "w");
    std::fwrite(text.data(), 1, text.size(), o);
    std::fclose(o);
  }
  EXPECT_EQ(cg_world_create(bad.c_str(), &w), CG_ERROR_LOAD);
  EXPECT_NE(std::string(cg_last_error()).find("nosuch"), std::string::npos) << cg_last_error();

  auto report = std::make_unique<cg_report>();
  EXPECT_EQ(cg_world_update(nullptr, nullptr, 6, report.get()), CG_ERROR_INVALID_ARGUMENT);
  cg_client* c = nullptr;
  const std::string key = test::SourcePath("configs/demo_keys/crane.key");
  EXPECT_EQ(cg_client_create("not-an-address", 47800, 0.01, key.c_str(), &c), CG_ERROR_NETWORK);
  EXPECT_NE(std::string(cg_last_error()).find("not-an-address"), std::string::npos) << cg_last_error();
  EXPECT_EQ(cg_client_create("127.0.0.1", 0, 0.01, key.c_str(), &c), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(cg_client_create("127.0.0.1", 47800, 0, key.c_str(), &c), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(cg_client_create("127.0.0.1", 47800, 0.01, nullptr, &c), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(cg_client_create("127.0.0.1", 47800, 0.01, "/nonexistent/crane.key", &c), CG_ERROR_LOAD);
  EXPECT_NE(std::string(cg_last_error()).find("/nonexistent/crane.key"), std::string::npos) << cg_last_error();
  const uint8_t zeros[32] = {};
  EXPECT_EQ(cg_client_create_with_key("127.0.0.1", 47800, 0.01, 1, zeros, 32, &c), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(cg_client_create_with_key("127.0.0.1", 47800, 0.01, 1, zeros, 16, &c), CG_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(c, nullptr);
  EXPECT_STREQ(cg_result_string(CG_ERROR_TIMEOUT), "timeout");
  char flags[64];
  cg_flags_string(CG_FLAG_DISAGREEMENT | CG_FLAG_STALE_ENVIRONMENT, flags, sizeof flags);
  EXPECT_STREQ(flags, "stale_environment,disagreement");
}

TEST(CApi, ClientQueriesAServerAndReportsALostOne) {
  cg_client* client = nullptr;
  const int port = test::FreeUdpPort();
  // 5 s: a first query took over 0.5 s under TSan on a loaded machine (the timeouts below are
  // expected ones and cost 5 s each).
  ASSERT_EQ(cg_client_create("127.0.0.1", port, 5.0, test::SourcePath("configs/demo_keys/crane.key").c_str(), &client), CG_OK);
  // The scans come from the scanner, under its own key (the crane's may not send them).
  cg_client* scanner = nullptr;
  ASSERT_EQ(cg_client_create("127.0.0.1", port, 5.0, test::SourcePath("configs/demo_keys/scanner.key").c_str(), &scanner), CG_OK);
  // A client whose key the server does not know (another key under the crane's id).
  ServerConfig known = ServerConfig::Load(test::SourcePath("configs/paper_server.yaml"));
  uint8_t wrong[32];
  std::copy(known.clients[0].key.key.begin(), known.clients[0].key.key.end(), wrong);
  wrong[5] ^= 0x40;
  cg_client* forger = nullptr;
  ASSERT_EQ(cg_client_create_with_key("127.0.0.1", port, 0.05, known.clients[0].key.id, wrong, 32, &forger), CG_OK);
  const double q[6] = {0, 0.433, -0.756, 0.745, -0.323, 0};
  auto report = std::make_unique<cg_report>();
  EXPECT_EQ(cg_client_query(client, q, 6, 0, report.get()), CG_ERROR_TIMEOUT);
  EXPECT_EQ(report->flags, CG_FLAG_LOST_SERVER);
  EXPECT_EQ(report->num_pairs, 0);
  EXPECT_NE(std::string(cg_last_error()).find("127.0.0.1:" + std::to_string(port)), std::string::npos);
  {
    ServerConfig config = ServerConfig::Load(test::SourcePath("configs/paper_server.yaml"));
    config.limits.query_deadline = 30.0;  // a starved test machine must not turn a slow query into a stop
    CollisionService service(config);
    service.set_log([](void*, const char*) {}, nullptr);
    UdpServer server(&service, "127.0.0.1", port);
    test::ServingThread serving(&server);
    EXPECT_EQ(cg_client_query(client, q, 6, 0, report.get()), CG_OK) << cg_last_error();
    EXPECT_EQ(report->flags, 0u);
    EXPECT_EQ(report->num_pairs, 26);
    EXPECT_GT(report->round_trip, 0);
    EXPECT_EQ(cg_client_request_report(client, report.get()), CG_OK);
    cg_server_status status;
    EXPECT_EQ(cg_client_status(client, &status), CG_OK);
    EXPECT_EQ(status.num_pairs, 26);
    EXPECT_EQ(status.replies, 2u);
    const float wall[9] = {4.0f, 0.0f, 0.5f, 4.0f, 0.1f, 0.5f, 4.0f, 0.2f, 0.5f};
    const double origin[3] = {5.6, 2.6, 2.4};
    EXPECT_EQ(cg_client_send_scan(scanner, wall, 3, origin, 0), CG_OK) << cg_last_error();
    EXPECT_EQ(cg_client_query(forger, q, 6, 0, report.get()), CG_ERROR_TIMEOUT);
    EXPECT_EQ(service.rejected(protocol::Reject::kBadMac), 1u);
  }
  EXPECT_EQ(cg_client_query(client, q, 6, 0, report.get()), CG_ERROR_TIMEOUT);
  cg_client_destroy(client);
  cg_client_destroy(scanner);
  cg_client_destroy(forger);
}

}  // namespace
}  // namespace craneguard
