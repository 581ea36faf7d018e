#pragma once
/// @file
/// Axis-aligned and oriented boxes, the separating-axis test, and box-in-box bounds: the
/// bounding-volume steps of the paper's Table I (steps 3, 5–8).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace craneguard {

/// An axis-aligned box in some frame F, by its corners (meters). Empty when any min > max.
struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(1.0);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-1.0);

  bool empty() const { return (min.array() > max.array()).any(); }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  Eigen::Vector3d half_size() const { return 0.5 * (max - min); }
  /// Grown by `delta` on every side (the paper's δx).
  Aabb Inflated(double delta) const { return {min.array() - delta, max.array() + delta}; }
  Aabb Intersection(const Aabb& o) const { return {min.cwiseMax(o.min), max.cwiseMin(o.max)}; }
  bool Contains(const Eigen::Vector3d& p) const { return (p.array() >= min.array()).all() && (p.array() <= max.array()).all(); }

  /// Tight bounds of 3×N float points; empty for no points.
  static Aabb Of(const Eigen::Matrix3Xf& points);
};

/// Clips the segment a→b to the box (slab method): false when it misses the box; else t0 ≤ t1
/// in [0, 1] are the kept part's parameters along a→b.
bool ClipSegmentToBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Aabb& box, double* t0, double* t1);

/// An oriented box: the AABB `box_F` of frame F placed in W by X_WF (an EOBB when box_F is inflated).
struct Obb {
  Eigen::Isometry3d X_WF = Eigen::Isometry3d::Identity();
  Aabb box_F;
};

/// Separating-axis test of two oriented boxes (15 candidate axes; Gottschalk et al. 1996).
/// True when they overlap or touch. RT-safe.
bool ObbsIntersect(const Obb& a, const Obb& b) noexcept;

/// The AABB, in a's frame, of the part of a that can lie inside b: a.box_F intersected with the
/// bounds of b's box expressed in a's frame (the paper's steps 7–8). Empty when they are disjoint
/// in that frame. RT-safe.
Aabb OverlapBoundsInFrameOf(const Obb& a, const Obb& b) noexcept;

}  // namespace craneguard
