// Client-side tools for a running collision server: status, load (round-trip statistics) and
// send-scan (an environment update from a cloud file).

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "base_pose_option.h"
#include "commands.h"
#include "io/local_origin.h"
#include "option_ranges.h"
#include "json_util.h"
#include "time_stats.h"
#include "craneguard/client/load_probe.h"
#include "craneguard/client/remote_world.h"
#include "craneguard/common/error.h"
#include "craneguard/io/cloud_io.h"

namespace craneguard::tools {
namespace {


std::unique_ptr<ServerClient> Open(const std::string& address, const std::string& key_file, double timeout) {
  ClientOptions o = ParseServerAddress(address);
  o.timeout = timeout;
  o.key = LoadKeyFile(key_file);
  return std::make_unique<ServerClient>(o);
}

// The key file every client command needs (the file's path, never the key itself).
void AddKeyOption(CLI::App* cmd, std::string* key_file) {
  cmd->add_option("--key", *key_file, "This client's key file, as the server's config names it (e.g. configs/demo_keys/crane.key)")
      ->required();
}

protocol::StatusReply FetchStatus(ServerClient* client, const std::string& address) {
  auto status = std::make_unique<protocol::StatusReply>();
  for (int attempt = 0; attempt < 5; ++attempt)
    if (client->GetStatus(status.get())) return *status;
  throw LoadError(address, "no collision server answers there");
}

nlohmann::json StatusJson(const protocol::StatusReply& s) {
  using protocol::Counter;
  char flags[160];
  protocol::FlagsToString(s.flags, flags, sizeof flags);
  const auto names = StatusNames(s);
  nlohmann::json j;
  j["flags"] = flags;
  j["uptime_s"] = s.uptime;
  j["environment_version"] = s.environment_version;
  j["joint_age_s"] = Number(s.joint_age);
  j["environment_age_s"] = s.environment_age;
  j["last_query_s"] = s.last_query_time;
  j["max_query_s"] = s.max_query_time;
  j["backend"] = names.size() > 0 ? names[0] : "";
  j["monitor"] = names.size() > 1 ? names[1] : "";
  j["num_positions"] = s.num_positions;
  j["pairs"] = nlohmann::json::array();
  for (std::size_t i = 2; i < names.size(); ++i) j["pairs"].push_back(names[i]);
  static const char* kCounters[] = {"datagrams", "replies", "joint_states", "report_requests", "environment_chunks", "environment_updates",
                                    "rejected", "invalid_joints", "deadline_misses", "monitor_checks", "disagreements", "send_errors",
                                    "protective_stops"};
  static_assert(sizeof kCounters / sizeof kCounters[0] == static_cast<std::size_t>(Counter::kCount), "a name for every counter");
  for (int i = 0; i < static_cast<int>(Counter::kCount); ++i) j["counters"][kCounters[i]] = s.counters[static_cast<std::size_t>(i)];
  for (int i = 1; i < protocol::kNumRejectReasons; ++i)
    j["rejected"][protocol::ToString(static_cast<protocol::Reject>(i))] = s.rejected[static_cast<std::size_t>(i)];
  return j;
}

void AddStatus(CLI::App* app) {
  auto address = std::make_shared<std::string>();
  auto key = std::make_shared<std::string>();
  CLI::App* cmd = app->add_subcommand("status", "Print a collision server's status, counters and pairs (JSON)");
  cmd->add_option("address", *address, "host:port of the server")->required();
  AddKeyOption(cmd, key.get());
  cmd->callback([address, key] {
    auto client = Open(*address, *key, 0.2);
    std::cout << StatusJson(FetchStatus(client.get(), *address)).dump(2) << "\n";
  });
}

struct LoadArgs {
  std::string address;
  std::string key;
  uint64_t requests = 100000;
  double max_seconds = 120;
  double timeout = 0.1;
  std::vector<double> q;
  bool json = false;
};

void AddLoad(CLI::App* app) {
  auto args = std::make_shared<LoadArgs>();
  CLI::App* cmd = app->add_subcommand("load", "Send joint states back to back and report round-trip times and lost replies");
  cmd->add_option("address", args->address, "host:port of the server")->required();
  cmd->add_option("--requests", args->requests, "How many requests")->capture_default_str()->check(Within(1, 1e9));
  cmd->add_option("--max-seconds", args->max_seconds, "Stop after this long even if not all were sent (then an error says so)")
      ->capture_default_str()->check(Within(1e-3, 86400));
  AddKeyOption(cmd, &args->key);
  cmd->add_option("--timeout", args->timeout, "s to wait for each reply before counting it lost")->capture_default_str()->check(Within(1e-6, 60));
  cmd->add_option("--q", args->q, "Joint positions (all of the server's model; default zeros)")->check(Within(-1e6, 1e6));
  cmd->add_flag("--json", args->json, "Print JSON");
  cmd->callback([args] {
    if (!(args->max_seconds > 0)) throw LoadError("--max-seconds", "must be > 0 s");
    auto client = Open(args->address, args->key, args->timeout);
    const protocol::StatusReply status = FetchStatus(client.get(), args->address);
    Eigen::VectorXd q = Eigen::VectorXd::Zero(status.num_positions);
    if (!args->q.empty()) {
      if (args->q.size() != status.num_positions)
        throw LoadError("--q", "the server's model has " + std::to_string(status.num_positions) + " joint positions, got " +
                                   std::to_string(args->q.size()));
      for (std::size_t i = 0; i < args->q.size(); ++i) q[static_cast<Eigen::Index>(i)] = args->q[i];
    }
    const LoadResult r = RunLoad(client.get(), q, args->requests, args->max_seconds);
    std::vector<double> us;
    for (double t : r.round_trip) us.push_back(t * 1e6);
    const TimeStats t = Summarize(us);
    nlohmann::json j{{"sent", r.sent},          {"answered", r.answered}, {"lost", r.lost},       {"flagged", r.flagged},
                     {"seconds", r.seconds},    {"rate_hz", r.rate()},    {"rtt_us_median", t.median}, {"rtt_us_p99", t.p99},
                     {"rtt_us_max", t.max},     {"rtt_us_mean", t.mean}};
    if (args->json) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << std::fixed << std::setprecision(1) << r.sent << " requests in " << r.seconds << " s: " << r.answered << " answered, "
                << r.lost << " lost, " << r.flagged << " flagged; " << std::setprecision(0) << r.rate() << " requests/s; round trip us: median "
                << std::setprecision(1) << t.median << ", p99 " << t.p99 << ", max " << t.max << "\n";
    }
    if (r.sent < args->requests)
      throw LoadError("--max-seconds", "stopped after " + std::to_string(args->max_seconds) + " s with " + std::to_string(r.sent) + " of " +
                                           std::to_string(args->requests) + " requests sent");
    if (r.lost > 0) throw LoadError(args->address, std::to_string(r.lost) + " requests got no reply");
  });
}

struct SendScanArgs {
  std::string address;
  std::string key;
  std::string file;
  std::vector<double> origin;
  std::vector<double> base_pose;  // empty: the cloud is in W
  bool replace = false;
  int chunk = 1000;
};

// A float's step is 1 mm at 16 km: the farthest coordinate a scan's datagram carries in W.
constexpr double kMaxSentCoordinate_m = 16000.0;

void AddSendScan(CLI::App* app) {
  auto args = std::make_shared<SendScanArgs>();
  CLI::App* cmd = app->add_subcommand("send-scan", "Send a cloud file to a server as an environment update (in the crane's frame W)");
  cmd->add_option("address", args->address, "host:port of the server")->required();
  cmd->add_option("cloud", args->file, "PLY/PCD/XYZ cloud, in W (or in the site's frame with --base-pose)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--origin", args->origin,
                  "Scanner position x y z (m) in the cloud's frame: W, or the site's with --base-pose (UTM-sized too, within ±1e8 m)")
      ->expected(3)
      ->required()
      ->check(Within(-kMaxWorldCoordinate_m, kMaxWorldCoordinate_m));
  AddBasePoseOption(cmd, &args->base_pose, "the cloud and --origin are placed in W, in double, before they are sent");
  cmd->add_flag("--replace", args->replace, "Replace the environment instead of merging into it");
  cmd->add_option("--chunk", args->chunk, "Points per datagram")->capture_default_str()->check(Within(1, 100'000));
  AddKeyOption(cmd, &args->key);
  cmd->callback([args] {
    const Eigen::Isometry3d X_WF = BasePose(args->base_pose).inverse();
    PointCloud cloud = ReadPointCloud(args->file);
    if (cloud.empty()) throw LoadError(args->file, "the cloud has no points to send");
    // Datagrams carry float32 coordinates in W: a georeferenced cloud goes in W's coordinates
    // (composed in double) where a float keeps 1 mm, and is refused beyond.
    internal::ReexpressInW(X_WF, &cloud);
    const Eigen::Matrix3Xd p_W = (cloud.X_W_local.linear() * cloud.points.cast<double>()).colwise() + cloud.X_W_local.translation();
    const double reach = p_W.cwiseAbs().maxCoeff();
    if (reach > kMaxSentCoordinate_m) {
      std::ostringstream what;
      what << "its points reach " << std::fixed << std::setprecision(0) << reach
           << " m from the crane's base (W's origin), beyond the 16 km within which a datagram's float32 coordinates keep 1 mm; "
           << (args->base_pose.empty() ? "give --base-pose, where the crane stands in the cloud's frame (the server scenario's environment.base_pose)"
                                       : "check --base-pose, or crop the cloud to the crane's surroundings");
      throw LoadError(args->file, what.str());
    }
    cloud.points = p_W.cast<float>();
    cloud.X_W_local = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d origin_W = X_WF * Eigen::Vector3d(args->origin[0], args->origin[1], args->origin[2]);
    if (!(origin_W.cwiseAbs().maxCoeff() <= kMaxSentCoordinate_m)) {
      std::ostringstream what;
      what << "--origin: the scanner stands " << std::fixed << std::setprecision(0) << origin_W.norm()
           << " m from the crane's base, farther than the 16 km its points may reach; "
           << (args->base_pose.empty() ? "with a georeferenced cloud give --base-pose" : "check --origin and --base-pose");
      throw ArgumentError(what.str());
    }
    // An update has at most 65535 chunks (the protocol's 16-bit count).
    const std::size_t chunks = (cloud.size() + static_cast<std::size_t>(args->chunk) - 1) / static_cast<std::size_t>(args->chunk);
    if (chunks > 65535)
      throw ArgumentError("--chunk: " + args->file + "'s " + std::to_string(cloud.size()) + " points in chunks of " + std::to_string(args->chunk) +
                          " make " + std::to_string(chunks) + " datagrams, more than the 65535 one update may have: give --chunk " +
                          std::to_string((cloud.size() + 65534) / 65535) + " or more");
    auto client = Open(args->address, args->key, 0.2);
    const protocol::AckState state = client->SendEnvironment(cloud, origin_W,
                                                             args->replace ? protocol::ChunkMode::kReplace : protocol::ChunkMode::kMerge,
                                                             args->chunk);
    if (state == protocol::AckState::kRejected) throw LoadError(args->address, "the server rejected the update (see its log)");
    if (state == protocol::AckState::kBusy)
      throw LoadError(args->address, "the server is still merging an earlier update; send again when it is done");
    if (state != protocol::AckState::kQueued)
      throw LoadError(args->address, "no reply acknowledged the whole update (is the server running there, and does it know this key?)");
    std::cout << "sent " << cloud.size() << " points; the server is merging them (see: craneguard status " << args->address << ")\n";
  });
}

}  // namespace

void AddKeygen(CLI::App* app) {
  auto id = std::make_shared<uint32_t>(0);
  auto file = std::make_shared<std::string>();
  CLI::App* cmd = app->add_subcommand("keygen", "Write a new client key file (random, mode 0600) for the server's clients table");
  cmd->add_option("id", *id, "The client's id, >= 1 (unique in the server's config)")->required();
  cmd->add_option("file", *file, "The key file to create (never overwritten)")->required();
  cmd->callback([id, file] {
    WriteNewKeyFile(*file, *id);
    std::cout << "wrote " << *file << " (client_id " << *id << "): name it in server.clients, give it to that client only\n";
  });
}

void AddClientCommands(CLI::App* app) {
  AddKeygen(app);
  AddStatus(app);
  AddLoad(app);
  AddSendScan(app);
}

}  // namespace craneguard::tools
