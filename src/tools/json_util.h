#pragma once
// JSON functions shared by the subcommands' --json output.

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace craneguard::tools {

/// A finite number, or null for ±inf/NaN (JSON has no infinity).
inline nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

inline nlohmann::json Vec3(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

}  // namespace craneguard::tools
