#include "craneguard/control/actuator_model.h"

#include <cmath>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard {

void ActuatorParams::Validate(const std::string& where) const {
  auto check = [&](bool ok, const char* key, double v, const char* range) {
    if (!ok) throw LoadError(where + "." + key, "out of range: " + std::to_string(v) + " (expected " + range + ")");
  };
  check(time_constant > 0 && time_constant <= 5, "time_constant", time_constant, "(0, 5] s");
  check(deadband >= 0 && deadband < 0.5, "deadband", deadband, "[0, 0.5)");
  check(max_acceleration_factor > 0 && max_acceleration_factor <= 1000, "max_acceleration_factor", max_acceleration_factor, "(0, 1000] 1/s");
  check(command_delay >= 0 && command_delay <= 0.2, "command_delay", command_delay, "[0, 0.2] s");
  check(step >= 1e-5 && step <= 0.01, "step", step, "[1e-5, 0.01] s");
  check(pendulum_length > 0 && pendulum_length <= 100, "pendulum_length", pendulum_length, "(0, 100] m");
  check(pendulum_damping >= 0 && pendulum_damping <= 1000, "pendulum_damping", pendulum_damping, "[0, 1000]");
  check(std::isnan(driver_deadband) || (driver_deadband >= 0 && driver_deadband < 0.5), "driver_deadband", driver_deadband, "[0, 0.5)");
}

ActuatorParams LoadActuatorParams(const std::string& yaml_file, const std::string& section) {
  return LoadActuatorParams(yaml_file, section, ActuatorParams{});
}

ActuatorParams LoadActuatorParams(const std::string& yaml_file, const std::string& section, const ActuatorParams& defaults) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  ActuatorParams p = defaults;
  if (!root.Has(section)) return p;
  const auto r = root.Child(section);
  r.CheckKeys({"time_constant", "deadband", "deadband_compensation", "max_acceleration_factor", "command_delay", "step",
               "pendulum_length", "pendulum_damping"});
  p.time_constant = r.Double("time_constant", p.time_constant);
  p.deadband = r.Double("deadband", p.deadband);
  p.deadband_compensation = r.Bool("deadband_compensation", p.deadband_compensation);
  p.max_acceleration_factor = r.Double("max_acceleration_factor", p.max_acceleration_factor);
  p.command_delay = r.Double("command_delay", p.command_delay);
  p.step = r.Double("step", p.step);
  p.pendulum_length = r.Double("pendulum_length", p.pendulum_length);
  p.pendulum_damping = r.Double("pendulum_damping", p.pendulum_damping);
  p.Validate(r.Where());
  return p;
}

}  // namespace craneguard
