#include "craneguard/server/server_config.h"

#include <cmath>

#include <filesystem>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard {

ServerConfig ServerConfig::Load(const std::string& path) {
  const auto root = internal::YamlReader::LoadFile(path);
  root.CheckKeys({"server", "limits", "monitor"});
  ServerConfig c;
  c.file = path;
  const auto s = root.Child("server");
  s.CheckKeys({"address", "port", "scenario", "max_clients", "max_update_points", "log_first", "log_every"});
  c.address = s.String("address", c.address);
  c.port = s.Int("port", c.port);
  if (c.port < 0 || c.port > 65535) throw LoadError(s.Where("port"), "must be in [0, 65535]");
  const std::string scenario = s.ResolvePath(s.String("scenario"));
  if (!std::filesystem::exists(scenario)) throw LoadError(s.Where("scenario"), "no such file " + scenario);
  c.scenario = Scenario::Load(scenario);
  c.max_clients = s.Int("max_clients", c.max_clients);
  if (c.max_clients < 1 || c.max_clients > 4096) throw LoadError(s.Where("max_clients"), "must be in [1, 4096]");
  const int max_points = s.Int("max_update_points", static_cast<int>(c.max_update_points));
  if (max_points < 1) throw LoadError(s.Where("max_update_points"), "must be ≥ 1");
  c.max_update_points = static_cast<std::size_t>(max_points);
  c.log_first = s.Int("log_first", c.log_first);
  c.log_every = s.Int("log_every", c.log_every);
  if (c.log_first < 0 || c.log_every < 1) throw LoadError(s.Where("log_every"), "log_first must be ≥ 0 and log_every ≥ 1");

  if (root.Has("limits")) {
    const auto l = root.Child("limits");
    l.CheckKeys({"joint_max_age", "environment_max_age", "query_deadline", "min_clearance"});
    c.limits.joint_max_age = l.Double("joint_max_age", c.limits.joint_max_age);
    c.limits.environment_max_age = l.Double("environment_max_age", c.limits.environment_max_age);
    c.limits.query_deadline = l.Double("query_deadline", c.limits.query_deadline);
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
    c.monitor.every = m.Int("every", c.monitor.every);
    c.monitor.bound = m.Double("bound", c.monitor.bound);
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
