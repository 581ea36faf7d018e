#pragma once
// JSON functions shared by the subcommands' --json output.

#include <algorithm>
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
/// Angles in (-π, π], pitch in [-π/2, π/2] (Eigen's eulerAngles keeps the first angle in [0, π],
/// which turns a heading of -0.5 rad into 2.64 rad with roll and pitch flipped).
inline nlohmann::json PoseJson(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d R = X.linear();
  const double roll = std::atan2(R(2, 1), R(2, 2)), pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0)), yaw = std::atan2(R(1, 0), R(0, 0));
  return {{"xyz", Vec3(X.translation())}, {"rpy", Vec3(Eigen::Vector3d(roll, pitch, yaw) + Eigen::Vector3d::Zero())}};
}

}  // namespace craneguard::tools
