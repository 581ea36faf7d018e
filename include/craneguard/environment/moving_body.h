#pragma once
/// @file
/// Something in the working area that moves or comes and goes while the crane runs: a person, a
/// vehicle, a stack that is taken away (the scene's `moving:` list, docs/scene.md). Its body is a
/// box standing on its base; the base centre follows a path of timed waypoints, straight between
/// them, and the body is present only over [appear_s, disappear_s).

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

enum class MovingKind {
  kPerson,   ///< a person on foot: 0.5 × 0.3 × 1.8 m by default, walking at most 1.6 m/s
  kVehicle,  ///< a truck or forklift: 4.5 × 2.0 × 2.5 m by default, at most 3 m/s
  kStack,    ///< a load or stack that is placed or taken away (size required), at most 3 m/s
};

/// The fastest each kind may move (m/s). A person's is the walking approach speed ISO 13855 uses
/// (1.6 m/s); a path faster than its kind's speed is refused, since the crane's separation from
/// people is sized for it.
double MaxSpeed(MovingKind kind);
/// "person", "vehicle", "stack".
const char* ToString(MovingKind kind);

struct Waypoint {
  double t = 0;                               ///< s from the start of the run
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  ///< the base centre (the bottom face's centre), W
};

struct MovingBody {
  std::string name;
  MovingKind kind = MovingKind::kPerson;
  Eigen::Vector3d size = Eigen::Vector3d(0.5, 0.3, 1.8);  ///< m along the body's x, y, z
  double yaw = 0;                   ///< rad about W's z: the body's x axis from W's x (fixed over the path)
  std::vector<Waypoint> path;       ///< at least one, times strictly increasing
  double appear_s = -std::numeric_limits<double>::infinity();
  double disappear_s = std::numeric_limits<double>::infinity();
  TriangleMesh mesh_B;              ///< its surface in its own frame B (origin at the base centre)

  /// Where it stands at t: before the first waypoint at the first, after the last at the last.
  Eigen::Isometry3d X_WB(double t) const;
  bool PresentAt(double t) const { return t >= appear_s && t < disappear_s; }
  /// The fastest segment of its path, m/s.
  double PeakSpeed() const;
};

/// A box body of `size` with its base centre at B's origin.
TriangleMesh MovingBodyMesh(const Eigen::Vector3d& size);

}  // namespace craneguard
