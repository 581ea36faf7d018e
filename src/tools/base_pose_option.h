#pragma once
// --base-pose: where the crane's base (the origin of its frame W) stands in a cloud file's frame
// F, as a scenario's environment.base_pose, for commands that read georeferenced clouds.

#include <cmath>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>

#include "common/yaml_reader.h"
#include "option_ranges.h"
#include "craneguard/common/error.h"

namespace craneguard::tools {

/// Adds --base-pose X Y Z ROLL PITCH YAW to `cmd` (x y z within ±1e8 m, angles within ±2π rad).
inline CLI::Option* AddBasePoseOption(CLI::App* cmd, std::vector<double>* values, const std::string& what) {
  return cmd->add_option("--base-pose", *values,
                         "x y z roll pitch yaw (m, rad): where the crane's base, the origin of its frame W, stands in the cloud "
                         "file's frame (a georeferenced site: easting, northing, height, heading as yaw; x y z within ±1e8 m, "
                         "angles within ±2π rad), as a scenario's environment.base_pose; " + what)
      ->expected(6)
      ->check(Within(-kMaxWorldCoordinate_m, kMaxWorldCoordinate_m));
}

/// X_FW from --base-pose's six numbers (identity when none were given). @throws ArgumentError.
inline Eigen::Isometry3d BasePose(const std::vector<double>& v) {
  if (v.empty()) return Eigen::Isometry3d::Identity();
  if (v.size() != 6) throw ArgumentError("--base-pose: expected 6 numbers: x y z roll pitch yaw (m, rad)");
  for (std::size_t i = 3; i < 6; ++i)
    if (!(std::abs(v[i]) <= 2 * M_PI)) throw ArgumentError("--base-pose: roll, pitch and yaw must be within ±2π rad");
  return internal::PoseFromXyzRpy({v[0], v[1], v[2]}, {v[3], v[4], v[5]});
}

}  // namespace craneguard::tools
