#pragma once
// The environments `craneguard bench` times the methods on, from the scenario's own scan or its
// scene, at a chosen density.

#include <cstdint>

#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard::tools {

/// The cloud with k − 1 jittered copies of every point (σ 1 cm): k× the density, same surfaces.
/// @pre k ≥ 1.
PointCloud Denser(const PointCloud& cloud, int k, uint64_t seed);

/// `count` points drawn uniformly over the scene's axis-aligned faces inside `area_W` (a box's
/// faces, a floor), each exactly on its face's plane: every floor point has the floor's one z.
/// The layout where most points of a tree node lie on one plane while another face (a box's side)
/// makes that plane's axis the node's widest. Faces not parallel to two axes are left out.
/// @throws ArgumentError when no axis-aligned face lies in the area.
PointCloud SampleAxisAlignedFaces(const TriangleMesh& scene_W, const Aabb& area_W, std::size_t count, uint64_t seed);

}  // namespace craneguard::tools
