#pragma once
/// @file
/// Scan processing: crop to the working area, remove the crane's own points, thin to a spacing.

#include <vector>

#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// keep[i]: point i lies inside `box` (in the cloud's owner frame W: X_W_local is applied).
std::vector<bool> InsideBox(const PointCloud& cloud, const Aabb& box);

/// Bounds of the cloud in W (its local bounds moved by X_W_local; exact for a translation).
Aabb BoundsInW(const PointCloud& cloud);
/// An axis-aligned box in W expressed as an axis-aligned box (its bounds) in the local frame
/// that X_W_local places in W. Unbounded boxes stay unbounded.
Aabb AreaInLocal(const Aabb& area_W, const Eigen::Isometry3d& X_W_local);
/// A box that contains every finite point.
Aabb UnboundedBox();

/// keep[i]: point i is farther than `radius` from every point of `other` (the self-filter, with
/// the crane's posed link clouds as `other`). Both clouds' X_W_local place them in one frame W.
std::vector<bool> FartherThan(const PointCloud& cloud, const PointCloud& other, double radius);

/// keep[i]: at least `min_neighbours` other points of the cloud lie within `radius` of point i
/// (the isolated-return filter; duplicates count as neighbours). radius 0 keeps every point.
std::vector<bool> HasNeighbours(const PointCloud& cloud, double radius, int min_neighbours);

/// The points (and their scan lines) with keep[i] set, in the same frame (X_W_local kept).
Scan SelectPoints(const Scan& scan, const std::vector<bool>& keep);
PointCloud SelectPoints(const PointCloud& cloud, const std::vector<bool>& keep);

/// Greedy thinning in input order: a point is kept unless a kept point lies closer than
/// `spacing`, so no two output points are closer than `spacing` and every input point is within
/// `spacing` of an output point. Deterministic; spacing 0 keeps everything.
PointCloud ThinToMinSpacing(const PointCloud& cloud, double spacing);

}  // namespace craneguard
