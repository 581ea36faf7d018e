#pragma once
/// @file
/// The mapped volume's boundary as an obstacle. An environment describes only the box its scans
/// were cropped to (the working area): outside it nothing was scanned, so an obstacle there is
/// invisible to every backend. For the crane that box's faces are therefore a wall, like a
/// scanned surface: a link may come as near as the margins allow and no nearer
/// (docs/unknown_space.md).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "craneguard/geometry/box.h"

namespace craneguard {

/// A link's nearest approach to the boundary of a box.
struct BoundaryApproach {
  /// Signed distance of the link's nearest point to the boundary, m: > 0 inside the box, < 0 by
  /// the distance back into it when the point is outside.
  double signed_distance = 0;
  int index = -1;          ///< the link point's column in the cloud
  Eigen::Vector3d p_WCa;   ///< the link point
  Eigen::Vector3d p_WCb;   ///< its nearest point on the boundary
  /// Unit, into the box: the direction that moves the point away from the wall (for a point
  /// outside, towards the box: the way back in, not Cb → Ca).
  Eigen::Vector3d nhat_W;
};

/// The link points p_AL (3×N, link frame A, posed by X_WA) nearest the boundary of `box_W`.
/// False (out untouched) for an empty cloud or a box whose every face is farther than
/// `farther_than` from the points' bounding sphere (center c_A, radius r, in A): the caller's
/// nearer obstacle stands. Faces at ±infinity are never near. RT-safe: no allocation.
bool NearestBoundaryApproach(const Eigen::Matrix3Xf& p_AL, const Eigen::Isometry3d& X_WA, const Eigen::Vector3d& c_A, double r,
                             const Aabb& box_W, double farther_than, BoundaryApproach* out) noexcept;

}  // namespace craneguard
