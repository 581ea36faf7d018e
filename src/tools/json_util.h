#pragma once
// JSON functions shared by the subcommands' --json output.

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace craneguard::tools {

/// A finite number, or null for ±inf/NaN (JSON has no infinity).
inline nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

inline nlohmann::json Vec3(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

/// A pose as a scenario writes it, {xyz, rpy} (m, rad; R = Rz(yaw) Ry(pitch) Rx(roll)).
inline nlohmann::json PoseJson(const Eigen::Isometry3d& X) {
  const Eigen::Vector3d ypr = X.linear().eulerAngles(2, 1, 0);
  return {{"xyz", Vec3(X.translation())}, {"rpy", Vec3(Eigen::Vector3d(ypr.z(), ypr.y(), ypr.x()))}};
}

}  // namespace craneguard::tools
