#pragma once
/// @file
/// A proven covering radius: an upper bound on the distance from ANY point of a mesh's surface to
/// its nearest sample, by conservative subdivision of each triangle (branch and bound).

#include "craneguard/geometry/point_cloud.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

struct CoveringRadiusBound {
  /// m; no surface point is farther than this from its nearest sample (proven, see below).
  double upper_m = 0.0;
  /// m; some surface point is this far from its nearest sample (a vertex or a sub-triangle's
  /// corner that was evaluated), so the exact covering radius lies in [lower_m, upper_m].
  double lower_m = 0.0;
  long sub_triangles = 0;  ///< sub-triangles examined (the work done)
};

/// How far from the origin a mesh and its samples may reach, m: as far as a mesh file may
/// (kMaxMeshCoordinate). Beyond, the bound's subdivision to millimetres would not end.
inline constexpr double kMaxCoveringCoordinate_m = 1e7;

/// @throws ArgumentError unless every triangle's vertex indices are in range and every vertex
/// is finite and within kMaxCoveringCoordinate_m of the origin; what
/// BoundCoveringRadius and SampleSurface take.
void CheckMeshWithinReach(const TriangleMesh& mesh);

/// For a sub-triangle T with corners v0, v1, v2 and any sample s, |p − s| is convex in p, so its
/// maximum over T is at a corner: sup_{p∈T} min_s |p − s| ≤ min_s max_i |v_i − s| =: U(T). The
/// corners give a lower bound L(T) = max_i min_s |v_i − s|. Triangles are split into four until
/// U − L ≤ `tolerance_m` or U cannot exceed the best lower bound found so far; the result is the
/// largest U of the leaves, so upper_m − (exact radius) ≤ tolerance_m (up to float rounding of
/// the samples, which are used as stored). Deeper than `max_depth` splits a leaf keeps its U.
/// `known_lower_m` (e.g. from a dense sample) only speeds up the pruning; it must be a distance
/// some surface point really has, or 0.
/// @throws ArgumentError when the mesh fails CheckMeshWithinReach, `samples` is empty or has a
/// coordinate that is not finite or beyond kMaxCoveringCoordinate_m, tolerance_m is not > 0, or
/// known_lower_m is not finite.
CoveringRadiusBound BoundCoveringRadius(const TriangleMesh& mesh, const PointCloud& samples, double tolerance_m = 2e-4,
                                        double known_lower_m = 0.0, int max_depth = 24);

}  // namespace craneguard
