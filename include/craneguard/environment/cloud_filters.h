#pragma once
/// @file
/// Scan processing: crop to the working area, remove the crane's own points, thin to a spacing.

#include <vector>

#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// keep[i]: point i lies inside `box`.
std::vector<bool> InsideBox(const PointCloud& cloud, const Aabb& box);

/// keep[i]: point i is farther than `radius` from every point of `other` (the self-filter, with
/// the crane's posed link clouds as `other`). Both clouds in the same frame.
std::vector<bool> FartherThan(const PointCloud& cloud, const PointCloud& other, double radius);

/// The points (and their scan lines) with keep[i] set.
Scan SelectPoints(const Scan& scan, const std::vector<bool>& keep);
PointCloud SelectPoints(const PointCloud& cloud, const std::vector<bool>& keep);

/// Greedy thinning in input order: a point is kept unless a kept point lies closer than
/// `spacing`, so no two output points are closer than `spacing` and every input point is within
/// `spacing` of an output point. Deterministic; spacing 0 keeps everything.
PointCloud ThinToMinSpacing(const PointCloud& cloud, double spacing);

}  // namespace craneguard
