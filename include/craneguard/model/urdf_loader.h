#pragma once
/// @file
/// Loads a RobotModel from a URDF file with urdfdom, and its collision meshes with assimp.
///
/// craneguard reads one extension element, ignored by other URDF readers:
/// @code{.xml}
///   <craneguard>
///     <tcp link="tcp"/>                       <!-- the tool centre point G -->
///     <passive joint="grabber_swing_pitch"/>  <!-- not actuated; read from a sensor -->
///   </craneguard>
/// @endcode

#include <string>
#include <vector>

#include "craneguard/model/robot_model.h"

namespace craneguard {

/// The largest length a model may have anywhere, in meters: a primitive's size, an origin's
/// offset, a prismatic limit and a mesh's reach from its link (after its scale). The largest
/// cranes are under 200 m; beyond this a value is a unit mistake, and float clouds would lose it.
inline constexpr double kMaxModelLength_m = 1000.0;

struct UrdfLoadOptions {
  /// Folders searched for package://NAME/ URIs (besides ROS_PACKAGE_PATH and the URDF's parents).
  std::vector<std::string> package_paths;
  bool use_ros_package_path = true;
  /// Overrides the <craneguard><tcp link=…/> element; empty means "use the file's, or guess".
  std::string tcp_link;
  /// Load collision meshes (false: kinematics only, faster).
  bool load_geometry = true;
};

/// @throws LoadError naming the file (and the line, element or URI) when it is missing, is not
///         well-formed XML, is not valid URDF, uses an unsupported joint type, names an unknown
///         joint in <craneguard>, references a collision mesh that cannot be loaded, or has a
///         length beyond kMaxModelLength_m.
RobotModel LoadUrdf(const std::string& path, const UrdfLoadOptions& options = {});

}  // namespace craneguard
