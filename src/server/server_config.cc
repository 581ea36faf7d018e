#include "craneguard/server/server_config.h"

#include <cmath>

#include <filesystem>

#include "common/input_file.h"
#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard {

ServerConfig ServerConfig::Load(const std::string& path) {
  const auto root = internal::YamlReader::LoadFile(path);
  root.CheckKeys({"server", "limits", "monitor"});
  ServerConfig c;
  c.file = path;
  const auto s = root.Child("server");
  s.CheckKeys({"address", "port", "scenario", "clients", "max_update_points", "max_environment_points", "log_first", "log_every"});
  c.address = s.String("address", c.address);
  c.port = s.Int("port", c.port);
  if (c.port < 0 || c.port > 65535) throw LoadError(s.Where("port"), "must be in [0, 65535]");
  const std::string scenario = s.ResolvePath(s.String("scenario"));
  if (!internal::PathExists(scenario)) throw LoadError(s.Where("scenario"), "no such file " + scenario);
  c.scenario = Scenario::Load(scenario);
  const int max_points = s.Int("max_update_points", static_cast<int>(c.max_update_points));
  if (max_points < 1 || max_points > 10000000) throw LoadError(s.Where("max_update_points"), "must be in [1, 10000000]");
  c.max_update_points = static_cast<std::size_t>(max_points);
  const int max_environment = s.Int("max_environment_points", static_cast<int>(c.max_environment_points));
  if (max_environment < 1 || max_environment > 10000000) throw LoadError(s.Where("max_environment_points"), "must be in [1, 10000000]");
  c.max_environment_points = static_cast<std::size_t>(max_environment);

  // The clients: a name, roles and a key file each. Without them nobody can talk to the server.
  const auto clients = s.Child("clients");
  if (!clients.IsSequence() || clients.size() == 0 || clients.size() > ServerConfig::kMaxClients)
    throw LoadError(s.Where("clients"), "must be a list of 1 to " + std::to_string(ServerConfig::kMaxClients) +
                                            " clients, each {name, roles, key_file}");
  for (std::size_t i = 0; i < clients.size(); ++i) {
    const auto e = clients[i];
    e.CheckKeys({"name", "roles", "key_file"});
    ClientConfig client;
    client.name = e.String("name");
    if (client.name.empty()) throw LoadError(e.Where("name"), "must not be empty");
    if (!e.Has("roles") || !e.Child("roles").IsSequence() || e.Child("roles").size() == 0)
      throw LoadError(e.Where("roles"), "must be a list of joint_sensor, controller, scanner");
    const auto roles = e.Child("roles");
    for (std::size_t r = 0; r < roles.size(); ++r) {
      const std::string role = roles[r].node().IsScalar() ? roles[r].node().as<std::string>() : "";
      if (role == "joint_sensor") client.roles |= kRoleJointSensor;
      else if (role == "controller") client.roles |= kRoleController;
      else if (role == "scanner") client.roles |= kRoleScanner;
      else throw LoadError(roles[r].Where(), "unknown role '" + role + "' (joint_sensor, controller, scanner)");
    }
    client.key = LoadKeyFile(e.ResolvePath(e.String("key_file")));
    for (const ClientConfig& other : c.clients) {
      if (other.name == client.name) throw LoadError(e.Where("name"), "a second client named '" + client.name + "'");
      if (other.key.id == client.key.id)
        throw LoadError(e.Where("key_file"), "client id " + std::to_string(client.key.id) + " is also client '" + other.name + "''s");
    }
    c.clients.push_back(std::move(client));
  }
  c.log_first = s.Int("log_first", c.log_first, 0, 1'000'000);
  c.log_every = s.Int("log_every", c.log_every, 1, 1'000'000'000);
  if (c.log_first < 0 || c.log_every < 1) throw LoadError(s.Where("log_every"), "log_first must be ≥ 0 and log_every ≥ 1");

  if (root.Has("limits")) {
    const auto l = root.Child("limits");
    l.CheckKeys({"joint_max_age", "joint_limit_tolerance", "environment_max_age", "query_deadline", "min_clearance"});
    c.limits.joint_max_age = l.Double("joint_max_age", c.limits.joint_max_age, 0, 60, "s");
    c.limits.joint_limit_tolerance = l.Double("joint_limit_tolerance", c.limits.joint_limit_tolerance);
    if (!(c.limits.joint_limit_tolerance >= 0 && c.limits.joint_limit_tolerance <= 1))
      throw LoadError(l.Where("joint_limit_tolerance"), "must be in [0, 1] (rad or m)");
    c.limits.environment_max_age = l.Double("environment_max_age", c.limits.environment_max_age, 0, 86400, "s");
    c.limits.query_deadline = l.Double("query_deadline", c.limits.query_deadline, 0, 10, "s");
    if (!(c.limits.joint_max_age > 0)) throw LoadError(l.Where("joint_max_age"), "must be > 0 s");
    if (!(c.limits.environment_max_age >= 0)) throw LoadError(l.Where("environment_max_age"), "must be ≥ 0 s (0: never stale)");
    if (!(c.limits.query_deadline > 0)) throw LoadError(l.Where("query_deadline"), "must be > 0 s");
    if (l.Has("min_clearance")) {
      c.limits.min_clearance = l.Double("min_clearance");
      if (!std::isfinite(c.limits.min_clearance) || std::abs(c.limits.min_clearance) > 100)
        throw LoadError(l.Where("min_clearance"), "must be a finite number of meters in [-100, 100]");
    }
  }
  if (root.Has("monitor")) {
    const auto m = root.Child("monitor");
    c.monitor.enabled = m.Bool("enabled", true);
    c.monitor.every = m.Int("every", c.monitor.every, 1, 1'000'000);
    c.monitor.bound = m.Double("bound", c.monitor.bound, 0, 10, "m");
    if (c.monitor.every < 1) throw LoadError(m.Where("every"), "must be ≥ 1 cycle");
    if (!(c.monitor.bound >= 0)) throw LoadError(m.Where("bound"), "must be ≥ 0 m");
    c.monitor.distance.backend = m.String("backend");
    c.monitor.distance.margin = c.scenario.distance.margin;
    c.monitor.distance.source = m.Where();
    for (const auto& key : m.Keys())
      if (key != "enabled" && key != "every" && key != "bound" && key != "backend")
        c.monitor.distance.options[key] = m.String(key);
    if (c.monitor.distance.backend == c.scenario.distance.backend && c.monitor.enabled)
      throw LoadError(m.Where("backend"), "the monitor must use a different backend than the primary ('" +
                                              c.monitor.distance.backend + "'): diverse channels");
  }
  return c;
}

}  // namespace craneguard
