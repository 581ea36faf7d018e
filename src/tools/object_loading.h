#pragma once
// Turns a file named on the command line into a distance object: clouds, meshes and OctoMaps.

#include <memory>
#include <string>

#include "craneguard/distance/distance_backend.h"
#include "time_stats.h"

namespace craneguard::tools {

/// .ply/.pcd/.xyz/.txt/.csv/.pts/.3d/.dat: its points (georeferenced ones relative to
/// points.X_W_local, which a caller composes with the pose it gives the object). .stl/.obj/.dae: the mesh (within kMaxModelLength_m of its origin), and `mesh_samples` points
/// sampled on it (seeded). .bt/.ot: the map, and its occupied voxel centres as points.
/// @throws LoadError naming the file.
ObjectGeometry LoadObjectFile(const std::string& path, int mesh_samples = 1000, uint64_t seed = 1);

}  // namespace craneguard::tools
