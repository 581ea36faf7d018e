// craneguard serve CONFIG.yaml: the collision server on UDP (docs/protocol.md).

#include <csignal>
#include <cstdio>
#include <iostream>
#include <thread>

#include "commands.h"
#include "option_ranges.h"
#include "craneguard/environment/environment.h"
#include "craneguard/server/udp_server.h"

namespace craneguard::tools {
namespace {

struct ServeArgs {
  std::string config;
  std::string address;
  int port = -1;
  double duration = 0;
  double query_deadline = 0;
  bool no_monitor = false;
};

UdpServer* g_server = nullptr;

extern "C" void StopServer(int) {
  if (g_server) g_server->Stop();
}

void Run(const ServeArgs& args) {
  ServerConfig config = ServerConfig::Load(args.config);
  if (!args.address.empty()) config.address = args.address;
  if (args.port >= 0) config.port = args.port;
  if (args.query_deadline > 0) config.limits.query_deadline = args.query_deadline;
  if (args.no_monitor) config.monitor.enabled = false;
  const double t0 = SteadySeconds();
  CollisionService service(config);
  UdpServer server(&service, config.address, config.port);
  const CollisionWorld& world = service.world();
  // The first line is for people and for scripts that wait for the server: it names the port.
  std::printf("craneguard serve: listening on %s:%d (%zu pairs, %d joint positions, backend %s, monitor %s, ready in %.2f s)\n",
              server.address().c_str(), server.port(), world.pairs().size(), service.model().num_positions(),
              world.backend().name().c_str(),
              config.monitor.enabled ? (config.monitor.distance.backend + " every " + std::to_string(config.monitor.every)).c_str() : "off",
              SteadySeconds() - t0);
  std::fflush(stdout);
  g_server = &server;
  std::signal(SIGINT, StopServer);
  std::signal(SIGTERM, StopServer);
  std::thread timer;
  if (args.duration > 0)
    timer = std::thread([&] {
      const double end = SteadySeconds() + args.duration;
      while (SteadySeconds() < end && g_server) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      server.Stop();
    });
  server.Run();
  if (timer.joinable()) timer.join();
  g_server = nullptr;
  using protocol::Counter;
  std::printf("craneguard serve: stopped: %llu datagrams, %llu replies, %llu rejected, %llu deadline misses, %llu disagreements\n",
              static_cast<unsigned long long>(service.counter(Counter::kDatagrams)),
              static_cast<unsigned long long>(service.counter(Counter::kReplies)),
              static_cast<unsigned long long>(service.counter(Counter::kRejected)),
              static_cast<unsigned long long>(service.counter(Counter::kDeadlineMisses)),
              static_cast<unsigned long long>(service.counter(Counter::kDisagreements)));
}

}  // namespace

void AddServeCommand(CLI::App* app) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* cmd = app->add_subcommand("serve", "Run the collision server on UDP (protocol: docs/protocol.md)");
  cmd->add_option("config", args->config, "Server YAML (configs/*.yaml)")->required();
  cmd->add_option("--address", args->address, "IPv4 address to bind (overrides server.address)");
  cmd->add_option("--port", args->port, "UDP port (overrides server.port; 0: any free port, printed)")->check(Within(0, 65535));
  cmd->add_option("--query-deadline", args->query_deadline, "Seconds a query may take (overrides limits.query_deadline)")->check(Within(1e-6, 10));
  cmd->add_flag("--no-monitor", args->no_monitor, "Run without the configured monitor backend");
  cmd->add_option("--duration", args->duration, "Stop after this many seconds (default: until SIGINT/SIGTERM)")->check(Within(1e-3, 1e7));
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
