#include "craneguard/control/actuator_uncertainty.h"

#include <sstream>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard {
namespace {

// The fields in Corner's bit order, with their model values.
struct Field {
  const char* key;
  ParamRange ActuatorUncertainty::*range;
  double ActuatorParams::*value;
};
constexpr std::array<Field, ActuatorUncertainty::kParameters> kFields = {{
    {"time_constant", &ActuatorUncertainty::time_constant, &ActuatorParams::time_constant},
    {"command_delay", &ActuatorUncertainty::command_delay, &ActuatorParams::command_delay},
    {"deadband", &ActuatorUncertainty::deadband, &ActuatorParams::deadband},
    {"max_acceleration_factor", &ActuatorUncertainty::max_acceleration_factor, &ActuatorParams::max_acceleration_factor},
    {"pendulum_damping", &ActuatorUncertainty::pendulum_damping, &ActuatorParams::pendulum_damping},
    {"pendulum_length", &ActuatorUncertainty::pendulum_length, &ActuatorParams::pendulum_length},
}};

}  // namespace

bool ActuatorUncertainty::Contains(const ActuatorParams& model, const ActuatorParams& plant) const {
  for (const Field& f : kFields) {
    const ParamRange& r = this->*f.range;
    if (r.stated() ? !r.Contains(plant.*f.value) : plant.*f.value != model.*f.value) return false;
  }
  return plant.deadband_compensation == model.deadband_compensation;
}

std::array<ActuatorParams, 2> ActuatorUncertainty::Extremes(const ActuatorParams& model) const {
  ActuatorParams far = model, near = model;
  auto set = [](const ParamRange& r, double* a, double* b, bool high_first) {
    if (!r.stated()) return;
    *a = high_first ? r.hi : r.lo;
    *b = high_first ? r.lo : r.hi;
  };
  set(time_constant, &far.time_constant, &near.time_constant, true);
  set(command_delay, &far.command_delay, &near.command_delay, true);
  set(max_acceleration_factor, &far.max_acceleration_factor, &near.max_acceleration_factor, false);
  set(deadband, &far.deadband, &near.deadband, false);
  // The driver still adds the model's deadband: a smaller valve deadband passes more flow.
  const double driver = std::isnan(model.driver_deadband) ? model.deadband : model.driver_deadband;
  if (deadband.stated()) far.driver_deadband = near.driver_deadband = driver;
  // The swing's terms take the length's two ends themselves (SafetyFilter); damping needs none.
  return {far, near};
}

ActuatorParams ActuatorUncertainty::Corner(const ActuatorParams& model, unsigned mask) const {
  ActuatorParams p = model;
  for (int k = 0; k < kParameters; ++k) {
    const ParamRange& r = this->*kFields[static_cast<std::size_t>(k)].range;
    if (r.stated()) p.*kFields[static_cast<std::size_t>(k)].value = (mask >> k) & 1u ? r.hi : r.lo;
  }
  if (deadband.stated()) p.driver_deadband = std::isnan(model.driver_deadband) ? model.deadband : model.driver_deadband;
  return p;
}

void ActuatorUncertainty::Validate(const std::string& where, const ActuatorParams& model) const {
  for (const Field& f : kFields) {
    const ParamRange& r = this->*f.range;
    if (!r.stated()) continue;
    const std::string key = where + "." + f.key;
    if (!(std::isfinite(r.lo) && std::isfinite(r.hi) && r.lo <= r.hi)) throw LoadError(key, "expected [lo, hi] with finite lo ≤ hi");
    // Both ends must be plants the actuator model can integrate.
    for (const double end : {r.lo, r.hi}) {
      ActuatorParams p = model;
      p.*f.value = end;
      try {
        p.Validate("actuators");
      } catch (const LoadError& e) {
        throw LoadError(key, std::string("an end of the range is ") + (e.what() + e.where().size() + 2));
      }
    }
    if (!r.Contains(model.*f.value)) {
      std::ostringstream s;
      s << "[" << r.lo << ", " << r.hi << "] does not contain the model's own value " << model.*f.value
        << " (the range is where the real crane's value lies around the model's)";
      throw LoadError(key, s.str());
    }
  }
}

ActuatorUncertainty LoadActuatorUncertainty(const std::string& yaml_file, const ActuatorParams& model, const std::string& section) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  ActuatorUncertainty u;
  if (!root.Has(section)) return u;
  const auto r = root.Child(section);
  std::vector<std::string> known;
  for (const Field& f : kFields) known.emplace_back(f.key);
  r.CheckKeys(known);
  for (const Field& f : kFields) {
    if (!r.Has(f.key)) continue;
    const std::vector<double> v = r.Doubles(f.key);
    if (v.size() != 2) throw LoadError(r.Where(f.key), "expected [lo, hi]");
    u.*f.range = ParamRange{v[0], v[1]};
  }
  u.Validate(r.Where(), model);
  return u;
}

}  // namespace craneguard
