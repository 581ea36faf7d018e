#pragma once
// The URDF loader on text already in memory (LoadUrdf adds the file checks): what the fuzz
// target drives. `path` names the text in errors and anchors relative mesh paths.

#include <string>

#include "craneguard/model/robot_model.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::internal {

RobotModel ParseUrdf(const std::string& xml, const std::string& path, const UrdfLoadOptions& options);

}  // namespace craneguard::internal
