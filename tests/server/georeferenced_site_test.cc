// A crane standing at a UTM position (a northing near 6.7e6 m) in a georeferenced site scan: the
// scenario's environment.base_pose places the file in the crane's frame W, and the in-process
// world, the C API's world, the collision server built from the same scenario, and a scan sent with
// `send-scan --base-pose` all give the distances a brute force in double on the file's own
// numbers gives, to a tenth of a millimetre (float UTM coordinates would be ~0.5 m off).

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "craneguard/c_api.h"
#include "craneguard/client/server_client.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/collision_service.h"
#include "craneguard/server/message_auth.h"
#include "craneguard/server/server_config.h"
#include "craneguard/server/udp_server.h"
#include "craneguard/sim/scenario.h"
#include "craneguard/world/collision_world.h"
#include "free_port.h"
#include "serving_thread.h"
#include "test_paths.h"
#include "tools/cli_runner.h"

namespace craneguard {
namespace {

// Where the crane's base stands in the site's frame U (UTM zone 32N-like), and its heading.
const Eigen::Vector3d kBase_U(512345.6789, 6712345.4321, 87.1234);
constexpr double kHeading = 0.7;  // rad, yaw of W in U

Eigen::Matrix3d R_UW() { return Eigen::AngleAxisd(kHeading, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

// A terrain patch in front of the crane, lifted by `lift` m, written in U as a survey would (0.1 mm
// digits). Returns the points in W from the file's numbers as read back, placed in double.
Eigen::Matrix3Xd WriteSite(const std::string& path, double lift) {
  std::ofstream out(path);
  std::vector<double> xyz_W;
  for (int i = 0; i < 17; ++i) {
    for (int j = 0; j < 16; ++j) {
      const Eigen::Vector3d p_W(1.0 + 0.25 * i, -1.5 + 0.25 * j, lift + 0.5 + 0.1 * std::sin(1.3 * i) * std::cos(0.7 * j));
      const Eigen::Vector3d p_U = R_UW() * p_W + kBase_U;
      char line[128];
      std::snprintf(line, sizeof line, "%.4f %.4f %.4f\n", p_U.x(), p_U.y(), p_U.z());
      out << line;
      std::istringstream back(line);
      Eigen::Vector3d read;
      back >> read.x() >> read.y() >> read.z();
      const Eigen::Vector3d placed = R_UW().transpose() * (read - kBase_U);
      xyz_W.insert(xyz_W.end(), {placed.x(), placed.y(), placed.z()});
    }
  }
  return Eigen::Map<const Eigen::Matrix3Xd>(xyz_W.data(), 3, static_cast<Eigen::Index>(xyz_W.size() / 3));
}

std::string WriteScenario(const std::string& dir) {
  const std::string path = dir + "/site.yaml";
  std::ofstream(path) << "scenario:\n"
                      << "  model: " << test::CraneUrdf() << "\n"
                      << "  scene: " << test::SourcePath("models/scenes/paper.yaml") << "\n"
                      << "  environment:\n"
                      << "    file: site_utm.xyz\n"
                      << "    unknown_space: 'off'\n"
                      << "    base_pose: {xyz: [512345.6789, 6712345.4321, 87.1234], rpy: [0, 0, 0.7]}\n"
                      << "  start: {tcp: [3.0, 0.3, 1.7], seed: [0.6, 0.5, -1.2, 0.3]}\n"
                      << "  goals: [{tcp: [4.4, -0.4, 1.6]}]\n"
                      << "distance: {backend: brute, margin: 10}\n"
                      << "collision: {environment_links: [grabber, rotator], self_collision: false, environment_margin: 10}\n";
  return path;
}

// The smallest distance from link `link`'s samples, posed by the world's kinematics in double,
// to any of `site_W`.
double BruteForce(const CollisionWorld& world, int link, const Eigen::Matrix3Xd& site_W) {
  const Eigen::Matrix3Xd p_W = world.kinematics().X_WL[static_cast<std::size_t>(link)] * world.link_cloud(link)->surface.cloud.points.cast<double>();
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < p_W.cols(); ++i) best = std::min(best, (site_W.colwise() - p_W.col(i)).colwise().norm().minCoeff());
  return best;
}

TEST(GeoreferencedSite, ACraneAtAUtmPositionMeasuresTheSiteScanToATenthOfAMillimetre) {
  const std::string dir = test::TempDir("georeferenced_site");
  const Eigen::Matrix3Xd site_W = WriteSite(dir + "/site_utm.xyz", 0.0);
  const Scenario scenario = Scenario::Load(WriteScenario(dir));
  ASSERT_LT((scenario.X_FW.translation() - kBase_U).norm(), 1e-9);
  const RobotModel model = LoadUrdf(scenario.model);
  const EnvironmentModel env = BuildScenarioEnvironment(scenario, LoadScene(scenario.scene));
  // Placed near W's origin: no local origin needed, every file point there to float rounding.
  EXPECT_FALSE(env.cloud.has_local_origin());
  ASSERT_EQ(env.cloud.size(), static_cast<std::size_t>(site_W.cols()));
  for (Eigen::Index i = 0; i < site_W.cols(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    for (Eigen::Index k = 0; k < site_W.cols(); ++k) nearest = std::min(nearest, (env.cloud.PointInW(k) - site_W.col(i)).norm());
    ASSERT_LT(nearest, 1e-5) << "file point " << i;
  }

  CollisionWorld world(model, scenario.collision, EnvironmentGeometry(env), CreateBackend(scenario.distance));
  const Eigen::VectorXd q0 = ScenarioStartConfiguration(scenario, model);
  ASSERT_EQ(world.Update(q0), WorldStatus::kOk);
  std::vector<double> truth(world.pairs().size(), std::numeric_limits<double>::quiet_NaN());
  int checked = 0;
  for (std::size_t i = 0; i < world.pairs().size(); ++i) {
    if (world.pairs()[i].link_b >= 0) continue;
    truth[i] = BruteForce(world, world.pairs()[i].link_a, site_W);
    ASSERT_EQ(world.results()[i].status, DistanceStatus::kWithinMargin) << world.pairs()[i].name;
    EXPECT_NEAR(world.results()[i].distance, truth[i], 1e-4) << world.pairs()[i].name;
    EXPECT_GT(truth[i], 0.2) << world.pairs()[i].name << ": the site lies clear of the crane";
    ++checked;
  }
  ASSERT_EQ(checked, 2);
  // The server also keeps the mapped volume's faces as a wall (the scene's working area, in W):
  // the site must be nearer than the wall for its distances to be the site's.
  CollisionWorld walled(model, scenario.collision, EnvironmentGeometry(env), CreateBackend(scenario.distance));
  walled.SetMappedVolume(env.mapped_volume_W);
  ASSERT_EQ(walled.Update(q0), WorldStatus::kOk);
  for (std::size_t i = 0; i < world.pairs().size(); ++i)
    if (std::isfinite(truth[i])) ASSERT_NEAR(walled.results()[i].distance, truth[i], 1e-4) << world.pairs()[i].name << " is nearer the wall";

  // The C API's world from the same file answers the same.
  {
    cg_world* c_world = nullptr;
    ASSERT_EQ(cg_world_create((dir + "/site.yaml").c_str(), &c_world), CG_OK) << cg_last_error();
    auto c_report = std::make_unique<cg_report>();
    ASSERT_EQ(cg_world_update(c_world, q0.data(), static_cast<int>(q0.size()), c_report.get()), CG_OK) << cg_last_error();
    for (std::size_t i = 0; i < world.pairs().size(); ++i)
      if (std::isfinite(truth[i])) EXPECT_NEAR(c_report->pairs[i].distance, truth[i], 1e-4) << "C API, " << world.pairs()[i].name;
    cg_world_destroy(c_world);
  }

  // The server built from the same scenario answers the same.
  ServerConfig config = ServerConfig::Load(test::SourcePath("configs/paper_server.yaml"));
  config.scenario = scenario;
  config.port = test::FreeUdpPort();
  config.limits.query_deadline = 30.0;  // a starved test machine must not turn a slow query into a stop
  CollisionService service(config);
  service.set_log([](void*, const char*) {}, nullptr);
  UdpServer server(&service, "127.0.0.1", config.port);
  test::ServingThread serving(&server);
  ClientOptions options;
  options.port = config.port;
  options.timeout = 10.0;
  options.key = LoadKeyFile(test::SourcePath("configs/demo_keys/crane.key"));
  ServerClient crane(options);
  auto report = std::make_unique<protocol::DistanceReport>();
  ASSERT_EQ(crane.Query(q0, 0, report.get()), 0u);
  ASSERT_EQ(report->num_pairs, world.pairs().size());
  for (std::size_t i = 0; i < world.pairs().size(); ++i)
    if (std::isfinite(truth[i])) EXPECT_NEAR(report->pairs[i].distance, truth[i], 1e-4) << "server, " << world.pairs()[i].name;
  const uint32_t version = report->environment_version;

  // A new scan of the site, 0.1 m higher, sent in U with the crane's base pose: it arrives in W.
  const Eigen::Matrix3Xd lifted_W = WriteSite(dir + "/lifted_utm.xyz", 0.1);
  const Eigen::Vector3d origin_U = R_UW() * Eigen::Vector3d(2.5, 0.3, 3.5) + kBase_U;
  char origin[128];
  std::snprintf(origin, sizeof origin, "%.4f %.4f %.4f", origin_U.x(), origin_U.y(), origin_U.z());
  const test::CliResult sent =
      test::RunCli("send-scan 127.0.0.1:" + std::to_string(config.port) + " " + dir + "/lifted_utm.xyz --replace --origin " + origin +
                   " --base-pose 512345.6789 6712345.4321 87.1234 0 0 0.7 --key " + test::SourcePath("configs/demo_keys/scanner.key"));
  ASSERT_EQ(sent.exit_code, 0) << sent.out;
  // The builder merges in the background: on a loaded machine under a sanitizer that took longer
  // than the 10 s this waited (the ASan stage failed here); it is waited for up to 120 s, and
  // returns as soon as the update is in.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (report->environment_version == version && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ASSERT_EQ(crane.Query(q0, 0, report.get()), 0u);
  }
  ASSERT_NE(report->environment_version, version) << "the update was not merged";
  for (std::size_t i = 0; i < world.pairs().size(); ++i) {
    if (!std::isfinite(truth[i])) continue;
    const double lifted = BruteForce(world, world.pairs()[i].link_a, lifted_W);
    EXPECT_LT(lifted, truth[i] - 0.05) << world.pairs()[i].name;
    EXPECT_GT(lifted, 0.1) << world.pairs()[i].name << ": beyond the server's self-filter radius (0.08 m)";
    EXPECT_NEAR(report->pairs[i].distance, lifted, 1e-4) << "after send-scan, " << world.pairs()[i].name;
  }

  // Without the base pose the same file would be sent 6.7e6 m off: refused before it connects.
  const test::CliResult refused = test::RunCli("send-scan 127.0.0.1:9 " + dir + "/lifted_utm.xyz --origin " + origin + " --key " +
                                               test::SourcePath("configs/demo_keys/scanner.key"));
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.out.find("give --base-pose"), std::string::npos) << refused.out;
}

// A base pose is a rigid motion within the coordinates a cloud file holds; a map cannot be turned.
TEST(GeoreferencedSite, ABasePoseOutOfRangeOrForAMapIsRefusedNamingTheKey) {
  const std::string dir = test::TempDir("georeferenced_site_refused");
  WriteSite(dir + "/site_utm.xyz", 0.0);
  const std::string base = WriteScenario(dir);
  std::string text;
  {
    std::ifstream in(base);
    std::stringstream s;
    s << in.rdbuf();
    text = s.str();
  }
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    std::ofstream(dir + "/bad.yaml") << t;
    try {
      Scenario::Load(dir + "/bad.yaml");
    } catch (const LoadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(with("512345.6789, 6712345.4321", "512345.6789, 2e8").find("base_pose.xyz"), std::string::npos);
  EXPECT_NE(with("rpy: [0, 0, 0.7]", "rpy: [0, 0, 70]").find("base_pose.rpy"), std::string::npos);
  EXPECT_NE(with("    file: site_utm.xyz\n", "").find("there is none"), std::string::npos);
  EnvironmentOptions options;
  options.X_FW = Scenario::Load(base).X_FW;
  try {
    LoadEnvironment(test::SourcePath("fuzz/seeds/yard.bt"), options);
    ADD_FAILURE() << "a map placed by a base pose was loaded";
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find("yard.bt: an OctoMap file's cells are aligned with its own frame"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace craneguard
