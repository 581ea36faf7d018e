#pragma once
/// @file
/// Ray casting (Embree) against the static world and, optionally, the crane's own links and the
/// site's moving bodies (people, vehicles) at their current poses, so a scanner's beams stop at
/// the crane and at whoever walks by as they do on a real machine.

#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

/// Where a beam stopped.
struct RayHit {
  double range = 0;     ///< m along the unit direction; +inf for no hit
  bool on_crane = false;  ///< it hit one of the crane's links
  bool hit() const { return range < 1e300; }
};

class RayCaster {
 public:
  /// `world_W`: the static surroundings in W (may be empty when links are given). `links_L`: one
  /// mesh per crane link in its own frame (empty meshes allowed); they start at the identity.
  /// `movers_B`: one mesh per moving body in its own frame; they start at the identity, present.
  /// @throws ArgumentError when there are no triangles at all.
  explicit RayCaster(const TriangleMesh& world_W, const std::vector<TriangleMesh>& links_L = {},
                     const std::vector<TriangleMesh>& movers_B = {});
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// Places every link (one pose per mesh given to the constructor) and commits the scene.
  void SetLinkPoses(const std::vector<Eigen::Isometry3d>& X_WL);
  /// Places every moving body (one pose per mesh given to the constructor), leaves out those not
  /// `present`, and commits the scene.
  void SetMoverPoses(const std::vector<Eigen::Isometry3d>& X_WB, const std::vector<bool>& present);

  /// The first surface along the unit direction within max_range.
  RayHit Cast(const Eigen::Vector3d& origin_W, const Eigen::Vector3d& dir_W, double max_range) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace craneguard
