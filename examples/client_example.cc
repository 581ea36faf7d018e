// craneguard's C++ client: stream joint states to a collision server at 100 Hz, react to its
// safety flags, and send it a new scan.
//
//   craneguard serve configs/paper_server.yaml &
//   client_example 127.0.0.1:47800 [CRANE_KEY SCANNER_KEY [URDF]]
//
// The joint states here sweep the slewing joint; a real controller sends its sensor readings.
// Two clients, as on a crane: the joint side (roles joint_sensor, controller) and the scanner,
// each with its own key (the bundled config's demo keys by default).

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <cstdlib>
#include <memory>
#include <thread>

#include "craneguard/client/remote_world.h"
#include "craneguard/model/urdf_loader.h"

int main(int argc, char** argv) {
  using namespace craneguard;
  // TIMEOUT_S overrides both clients' timeouts (a test against a sanitized, slower server).
  if (argc != 2 && argc != 4 && argc != 5 && argc != 6) {
    std::fprintf(stderr, "usage: %s HOST:PORT [CRANE_KEY SCANNER_KEY [URDF [TIMEOUT_S]]]\n", argv[0]);
    return 2;
  }
  const double timeout_override_s = argc == 6 ? std::atof(argv[5]) : 0.0;
  try {
    ClientOptions options = ParseServerAddress(argv[1]);
    options.timeout = timeout_override_s > 0 ? timeout_override_s : 0.005;  // half a control period: late is as bad as lost
    options.key = LoadKeyFile(argc >= 4 ? argv[2] : CRANEGUARD_SOURCE_DIR "/configs/demo_keys/crane.key");
    ServerClient client(options);
    ClientOptions scanner_options = options;
    scanner_options.timeout = timeout_override_s > 0 ? timeout_override_s : 0.2;
    scanner_options.key = LoadKeyFile(argc >= 4 ? argv[3] : CRANEGUARD_SOURCE_DIR "/configs/demo_keys/scanner.key");
    ServerClient scanner(scanner_options);
    const RobotModel model = LoadUrdf(argc >= 5 ? argv[4] : CRANEGUARD_SOURCE_DIR "/models/hiab_xs033/crane.urdf");
    RemoteWorld world(model, &client);  // asks the server for its pairs
    std::printf("server %s: backend %s, monitor %s, %zu pairs\n", argv[1], world.backend_name().c_str(),
                world.monitor_name().empty() ? "off" : world.monitor_name().c_str(), world.pairs().size());

    Eigen::VectorXd q = Eigen::VectorXd::Zero(model.num_positions());
    q << 0.6, 0.675, -1.35, 0.1, -0.676, 0.0;
    auto next = std::chrono::steady_clock::now();
    int stops = 0;
    for (int cycle = 0; cycle < 200; ++cycle) {  // 2 s at 100 Hz
      q[0] = 0.6 - 0.004 * cycle;
      const uint32_t flags = world.Update(q, 0.001);
      if (flags != 0) {
        ++stops;  // a controller would ramp its command down now (ApfController::StopStep)
        char why[128];
        protocol::FlagsToString(flags, why, sizeof why);
        if (stops <= 3) std::printf("  cycle %d: stop (%s)\n", cycle, why);
      }
      if (cycle % 50 == 0) {
        double nearest = INFINITY;
        std::string pair = "none";
        for (std::size_t i = 0; i < world.results().size(); ++i)
          if (world.results()[i].within_margin() && world.results()[i].distance < nearest) {
            nearest = world.results()[i].distance;
            pair = world.pairs()[i].name;
          }
        std::printf("  cycle %3d: nearest %s %.3f m, round trip %.0f us, server query %.0f us\n", cycle, pair.c_str(), nearest,
                    client.last_round_trip() * 1e6, world.report().query_time * 1e6);
      }
      next += std::chrono::milliseconds(10);
      std::this_thread::sleep_until(next);
    }
    std::printf("%d of 200 cycles flagged\n", stops);

    // A new scan: a 1 m wall at x = 5, seen from the mast; merged while queries continue.
    PointCloud wall;
    wall.points.resize(3, 21 * 21);
    for (int i = 0; i < 21 * 21; ++i) wall.points.col(i) = Eigen::Vector3f(4.5f, -0.5f + 0.05f * (i % 21), 0.05f * (i / 21));
    const auto state = scanner.SendEnvironment(wall, Eigen::Vector3d(5.6, 2.6, 2.4), protocol::ChunkMode::kMerge, 100);
    std::printf("scan of %zu points: %s\n", wall.size(), state == protocol::AckState::kQueued ? "queued for merging" : "not accepted");
    return state == protocol::AckState::kQueued ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "client_example: %s\n", e.what());
    return 1;
  }
}
